// One round nozzle blowing into still air, in 3D: the cylinder x in [0, L d], r < R d around
// the jet axis x, closed at x = 0 by the nozzle plate with one exit disk of diameter d. The 3D
// counterpart of meshes/nozzle_jet.geo (same parameters, groups and size field with
// r = sqrt(y^2 + z^2)); for 3D runs and for checking the axisymmetric one. Tetrahedra grow
// fast with 1/h^3: 12,476 nodes for h = 0.2, 72,977 for h = 0.1 (gmsh 4.8).
//   d, length, radius, h, far: as in nozzle_jet.geo (h default 0.1 here).
// Physical groups: "exit" (the disk), "plate", "open_side" (r = R d), "outlet" (x = L d),
// volume "air".
DefineConstant[ d = 2.0e-3, length = 80, radius = 20, h = 0.1, far = 40 ];
SetFactory("OpenCASCADE");
L = length * d;
R = radius * d;
Cylinder(1) = {0, 0, 0, L, 0, 0, R};
Disk(100) = {0, 0, 0, d / 2};
Rotate {{0, 1, 0}, {0, 0, 0}, Pi / 2} { Surface{100}; }
BooleanFragments{ Volume{1}; Delete; }{ Surface{100}; Delete; }
eps = 1e-3 * d;
exit() = Surface In BoundingBox{-eps, -d / 2 - eps, -d / 2 - eps, eps, d / 2 + eps, d / 2 + eps};
x0() = Surface In BoundingBox{-eps, -R - eps, -R - eps, eps, R + eps, R + eps};
outlet() = Surface In BoundingBox{L - eps, -R - eps, -R - eps, L + eps, R + eps, R + eps};
all() = Boundary{ Volume{1}; };
plate() = x0();
plate() -= exit();
side() = all();
side() -= x0();
side() -= outlet();

Field[1] = MathEval;
Field[1].F = Sprintf("Min(%g, %g * (%g + 0.18 * x) + 0.3 * Max(0, Sqrt(y*y + z*z) - 2.5 * (%g + 0.09 * x)))",
                     far * h * d, h, d, d / 2);
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;

Physical Surface("exit") = exit();
Physical Surface("plate") = plate();
Physical Surface("open_side") = side();
Physical Surface("outlet") = outlet();
Physical Volume("air") = {1};
