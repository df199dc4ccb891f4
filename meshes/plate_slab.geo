// A liquid pool against a vertical plate, [0, Lx] x [0, Ly] (lengths in units of a), one
// cell thick in z, of square hexahedra of side a / N (transfinite): the meniscus at a
// plate. Patches: plate (x = 0), far (x = Lx a), bottom (y = 0), top (y = Ly a),
// front_back (z = 0 and z = a / N).
DefineConstant[ a = {1, Name "a"}, N = {16, Name "N"}, Lx = {8, Name "Lx"}, Ly = {4, Name "Ly"} ];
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
// out[2..5]: the faces swept from lines 1 (y = 0), 2 (x = L), 3 (y = H), 4 (x = 0).
Physical Surface("bottom") = {out[2]};
Physical Surface("far") = {out[3]};
Physical Surface("top") = {out[4]};
Physical Surface("plate") = {out[5]};
Physical Surface("front_back") = {1, out[0]};
Physical Volume("fluid") = {out[1]};
