// 2D channel with a cylinder: the DFG flow-around-a-cylinder benchmark geometry
// (Schäfer & Turek 1996): channel 2.2 x 0.41 m, cylinder of diameter 0.1 m centred at
// (0.2, 0.2). Parameters (override with [mesh.parameters]):
//   lc       element size away from the cylinder (m)
//   lc_cyl   element size on the cylinder (m)
// Physical groups: "inlet" (x = 0), "outlet" (x = 2.2), "walls" (y = 0 and y = 0.41),
// "cylinder", surface "fluid".
DefineConstant[ lc = 0.03, lc_cyl = 0.006, L = 2.2, H = 0.41, xc = 0.2, yc = 0.2, r = 0.05 ];
Point(1) = {0, 0, 0, lc};
Point(2) = {L, 0, 0, lc};
Point(3) = {L, H, 0, lc};
Point(4) = {0, H, 0, lc};
Point(5) = {xc, yc, 0, lc_cyl};
Point(6) = {xc + r, yc, 0, lc_cyl};
Point(7) = {xc, yc + r, 0, lc_cyl};
Point(8) = {xc - r, yc, 0, lc_cyl};
Point(9) = {xc, yc - r, 0, lc_cyl};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Circle(5) = {6, 5, 7};
Circle(6) = {7, 5, 8};
Circle(7) = {8, 5, 9};
Circle(8) = {9, 5, 6};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1, 2};
// refine towards the cylinder and its wake
Field[1] = Distance;
Field[1].CurvesList = {5, 6, 7, 8};
Field[2] = Threshold;
Field[2].InField = 1;
Field[2].SizeMin = lc_cyl;
Field[2].SizeMax = lc;
Field[2].DistMin = 0.02;
Field[2].DistMax = 0.3;
Background Field = 2;
Mesh.MeshSizeExtendFromBoundary = 0;
Physical Curve("walls") = {1, 3};
Physical Curve("outlet") = {2};
Physical Curve("inlet") = {4};
Physical Curve("cylinder") = {5, 6, 7, 8};
Physical Surface("fluid") = {1};
