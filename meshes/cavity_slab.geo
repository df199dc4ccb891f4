// Lid-driven cavity as a one-cell-thick slab: unit square [0,1]^2 of N x N hexahedra,
// thickness 1/N in z. Patches: lid (y = 1), walls (x = 0, x = 1, y = 0),
// front_back (z = 0 and z = 1/N; free-slip planes make the flow two-dimensional).
DefineConstant[ N = {32, Name "N"} ];
SetFactory("Built-in");
Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {1, 1, 0}; Point(4) = {0, 1, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve {1, 2, 3, 4} = N + 1;
Transfinite Surface {1};
Recombine Surface {1};
out[] = Extrude {0, 0, 1 / N} { Surface{1}; Layers{1}; Recombine; };
// out[0] top (z = 1/N), out[1] volume, out[2..5] sides on lines 1..4 (y=0, x=1, y=1, x=0)
Physical Surface("lid") = {out[4]};
Physical Surface("walls") = {out[2], out[3], out[5]};
Physical Surface("front_back") = {1, out[0]};
Physical Volume("fluid") = {out[1]};
