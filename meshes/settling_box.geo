// Box [0,Lx] x [0,Ly] x [0,Lz] of structured hexahedra of edge ~h (transfinite), for
// settling spheres (cases/drag, cases/ten-cate, cases/dkt). Patches: bottom, top, sides.
// gmsh -3 settling_box.geo -setnumber Lx 0.02 -setnumber Ly 0.02 -setnumber Lz 0.06 -setnumber h 0.0005
DefineConstant[ Lx = {0.02, Name "Lx"}, Ly = {0.02, Name "Ly"}, Lz = {0.06, Name "Lz"},
                h = {0.001, Name "h"} ];

SetFactory("Built-in");
Point(1) = {0, 0, 0};  Point(2) = {Lx, 0, 0};  Point(3) = {Lx, Ly, 0};  Point(4) = {0, Ly, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = Round(Lx / h) + 1;
Transfinite Curve{2, 4} = Round(Ly / h) + 1;
Transfinite Surface{1};
Recombine Surface{1};
out[] = Extrude {0, 0, Lz} { Surface{1}; Layers{Round(Lz / h)}; Recombine; };
// out[0] top, out[1] volume, out[2..5] sides
Physical Surface("bottom") = {1};
Physical Surface("top") = {out[0]};
Physical Surface("sides") = {out[2], out[3], out[4], out[5]};
Physical Volume("fluid") = {out[1]};
