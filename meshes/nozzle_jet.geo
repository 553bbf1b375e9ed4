// One round nozzle of a valve bar blowing into still air: the axisymmetric half-plane
// (x along the jet axis, y = r >= 0) of a nozzle plate at x = 0 with one exit of diameter d
// (docs/MODEL.md, "Nozzle exit conditions"; issue 18). For [fluid] geometry = "axisymmetric".
//
//   r = R d  +---------------- open_side ------------------+
//            |                                              |
//     plate  |                  air                         | outlet
//            |                                              |
//   r = d/2  +                                              |
//     exit   |  ->   jet                                    |
//   r = 0    +------------------ axis ----------------------+  x = L d
//
// Parameters (override with [mesh.parameters]; [jet] diameter_parameter = "d" sets d to the
// notional-nozzle diameter d_eq of the supply pressure):
//   d       exit diameter (m)
//   length  domain length L in exit diameters (80: the self-similar region 20-60 d and room
//           for the outlet)
//   radius  domain radius R in exit diameters (20)
//   h       element size at the exit and in the shear layer, in exit diameters: THE resolution
//           knob (halve it for the mesh-convergence check; every size below scales with it)
//   far     largest element, in units of h (40: 2 d for h = 0.05)
// Element size: in the jet, h (d + 0.18 x) (about 10 elements across the half-width
// b = d/2 + 0.09 x of the spreading jet, 20 across the exit); outside its edge r = 2.5 b it
// grows by 0.3 per unit distance, up to far h d. The lip (x = 0, r = d/2) has the exit size.
// Physical groups: "exit" (x = 0, r < d/2: inflow), "plate" (x = 0, r > d/2: wall),
// "axis" (r = 0: slip/symmetry), "open_side" (r = R d) and "outlet" (x = L d): open
// boundaries, kind "pressure" (do-nothing at ambient p, which lets the entrained air in);
// surface "air".
DefineConstant[ d = 2.0e-3, length = 80, radius = 20, h = 0.05, far = 40 ];
L = length * d;
R = radius * d;
Point(1) = {0, 0, 0};
Point(2) = {0, d / 2, 0};
Point(3) = {0, R, 0};
Point(4) = {L, R, 0};
Point(5) = {L, 0, 0};
Line(1) = {1, 2};  // exit
Line(2) = {2, 3};  // plate
Line(3) = {3, 4};  // open side
Line(4) = {4, 5};  // outlet
Line(5) = {5, 1};  // axis
Curve Loop(1) = {1, 2, 3, 4, 5};
Plane Surface(1) = {1};

Field[1] = MathEval;
Field[1].F = Sprintf("Min(%g, %g * (%g + 0.18 * x) + 0.3 * Max(0, y - 2.5 * (%g + 0.09 * x)))",
                     far * h * d, h, d, d / 2);
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;

Physical Curve("exit") = {1};
Physical Curve("plate") = {2};
Physical Curve("open_side") = {3};
Physical Curve("outlet") = {4};
Physical Curve("axis") = {5};
Physical Surface("air") = {1};
