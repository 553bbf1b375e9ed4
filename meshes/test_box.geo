// Box [0,lx]x[0,ly]x[0,lz] for tests and benchmarks; groups bottom (y=0), top (y=ly),
// sides (the four vertical walls) and the volume "fluid".
DefineConstant[ lc = 0.1, lx = 1.0, ly = 1.0, lz = 1.0 ];
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, lx, ly, lz};
Mesh.CharacteristicLengthMin = lc;
Mesh.CharacteristicLengthMax = lc;
eps = 1e-6;
bottom() = Surface In BoundingBox{-eps, -eps, -eps, lx + eps, eps, lz + eps};
top() = Surface In BoundingBox{-eps, ly - eps, -eps, lx + eps, ly + eps, lz + eps};
all() = Boundary{ Volume{1}; };
sides() = all();
sides() -= bottom();
sides() -= top();
Physical Surface("bottom") = bottom();
Physical Surface("top") = top();
Physical Surface("sides") = sides();
Physical Volume("fluid") = {1};
