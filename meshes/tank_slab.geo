// A rectangular tank [0, L] x [0, H], one cell thick in z, of square hexahedra of size
// a / N (transfinite): the 2D-slab dam break and still-liquid cases. Patches: walls
// (x = 0, x = L, y = 0), top (y = H), front_back (z = 0 and z = a / N).
DefineConstant[ a = {0.05715, Name "a"}, N = {16, Name "N"}, Lx = {5, Name "Lx"}, Ly = {2.5, Name "Ly"} ];
SetFactory("Built-in");
h = a / N;
L = Lx * a; H = Ly * a;
Point(1) = {0, 0, 0, h}; Point(2) = {L, 0, 0, h}; Point(3) = {L, H, 0, h}; Point(4) = {0, H, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = Round(Lx * N) + 1;
Transfinite Curve{2, 4} = Round(Ly * N) + 1;
Transfinite Surface{1};
Recombine Surface{1};
out[] = Extrude {0, 0, h} { Surface{1}; Layers{1}; Recombine; };
Physical Surface("walls") = {out[2], out[3], out[5]};
Physical Surface("top") = {out[4]};
Physical Surface("front_back") = {1, out[0]};
Physical Volume("fluid") = {out[1]};
