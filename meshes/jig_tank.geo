// Water-jig tank (CASES.md §1): x and z horizontal, y vertical.
// Parameters (override with [mesh.parameters] in the case file):
//   lc     fluid element size (m), ≈ 2–3 grain diameters
//   width  tank width in x and z (m); 0.33 for the laboratory jig
//   height tank height (m); 0.35
// Physical groups: "bottom" (the pulsed inflow grid, y = 0), "top" (open, pressure),
// "walls" (the four lateral walls), volume "water".
DefineConstant[ lc = 0.03, width = 0.33, depth = -1, height = 0.35 ];
If (depth <= 0)
  depth = width;
EndIf
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, width, height, depth};
Mesh.CharacteristicLengthMin = lc;
Mesh.CharacteristicLengthMax = lc;
Mesh.Optimize = 1;
eps = 1e-6;
bottom() = Surface In BoundingBox{-eps, -eps, -eps, width + eps, eps, depth + eps};
top() = Surface In BoundingBox{-eps, height - eps, -eps, width + eps, height + eps, depth + eps};
all() = Boundary{ Volume{1}; };
walls() = all();
walls() -= bottom();
walls() -= top();
Physical Surface("bottom") = bottom();
Physical Surface("top") = top();
Physical Surface("walls") = walls();
Physical Volume("water") = {1};
