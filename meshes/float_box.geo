// Box [0,L] x [0,W] x [0,H] (W = L unless given) of structured hexahedra of edge R/N
// (transfinite), for spheres of radius R at a free surface (cases/capillary/). Patches:
// bottom, top, sides.
// gmsh -3 float_box.geo -setnumber N 6
DefineConstant[ L = {4, Name "L"}, H = {5, Name "H"}, R = {1, Name "R"},
                N = {6, Name "N"} ];
DefineConstant[ W = {L, Name "W"} ];
h = R / N;

SetFactory("Built-in");
Point(1) = {0, 0, 0};  Point(2) = {L, 0, 0};  Point(3) = {L, W, 0};  Point(4) = {0, W, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = Round(L / h) + 1;
Transfinite Curve{2, 4} = Round(W / h) + 1;
Transfinite Surface{1};
Recombine Surface{1};
out[] = Extrude {0, 0, H} { Surface{1}; Layers{Round(H / h)}; Recombine; };
Physical Surface("bottom") = {1};
Physical Surface("top") = {out[0]};
Physical Surface("sides") = {out[2], out[3], out[4], out[5]};
Physical Volume("fluid") = {out[1]};
