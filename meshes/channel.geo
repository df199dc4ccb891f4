// Plane channel [0, 2] x [0, 1] x [0, W] for Poiseuille and Couette flow.
// N cells across the height; Tets = 0: structured hexahedra, one layer thick (W = 1/N);
// Tets = 1: unstructured tetrahedra of size 1/N, W = 0.25.
// Patches: inlet (x = 0), outlet (x = 2), bottom (y = 0), top (y = 1),
// front_back (z = 0 and z = W; free-slip planes keep the flow two-dimensional).
DefineConstant[ N = {8, Name "N"}, Tets = {0, Name "Tets"} ];
SetFactory("Built-in");
W = (Tets == 0) ? 1 / N : 0.25;
Point(1) = {0, 0, 0}; Point(2) = {2, 0, 0}; Point(3) = {2, 1, 0}; Point(4) = {0, 1, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
If (Tets == 0)
  Transfinite Curve {1, 3} = 2 * N + 1;
  Transfinite Curve {2, 4} = N + 1;
  Transfinite Surface {1};
  Recombine Surface {1};
  out[] = Extrude {0, 0, W} { Surface{1}; Layers{1}; Recombine; };
Else
  Mesh.MeshSizeMin = 1 / N;
  Mesh.MeshSizeMax = 1 / N;
  Mesh.Algorithm3D = 1;
  Mesh.Optimize = 1;
  out[] = Extrude {0, 0, W} { Surface{1}; };
EndIf
// out[0] z = W face, out[1] volume, out[2..5] on lines 1..4 (y=0, x=2, y=1, x=0)
Physical Surface("bottom") = {out[2]};
Physical Surface("outlet") = {out[3]};
Physical Surface("top") = {out[4]};
Physical Surface("inlet") = {out[5]};
Physical Surface("front_back") = {1, out[0]};
Physical Volume("fluid") = {out[1]};
