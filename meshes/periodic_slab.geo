// Unit square [0,1]^2 of N x N hexahedra, one layer of thickness 1/N in z, with the
// meshes of opposite x and y faces declared periodic (gmsh `Periodic Surface`).
// Patches xmin/xmax and ymin/ymax (to be joined periodically), front_back (z faces;
// free-slip planes make the flow two-dimensional). For the Taylor-Green vortex.
DefineConstant[ N = {16, Name "N"} ];
SetFactory("Built-in");
Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {1, 1, 0}; Point(4) = {0, 1, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {4, 3}; Line(4) = {1, 4};
Curve Loop(1) = {1, 2, -3, -4};
Plane Surface(1) = {1};
Transfinite Curve {1, 2, 3, 4} = N + 1;
Transfinite Surface {1};
Recombine Surface {1};
Periodic Curve {3} = {1} Translate {0, 1, 0};
Periodic Curve {2} = {4} Translate {1, 0, 0};
out[] = Extrude {0, 0, 1 / N} { Surface{1}; Layers{1}; Recombine; };
// out[0] top (z = 1/N), out[1] volume, out[2..5] on lines 1, 2, -3, -4 (y=0, x=1, y=1, x=0)
Physical Surface("ymin") = {out[2]};
Physical Surface("xmax") = {out[3]};
Physical Surface("ymax") = {out[4]};
Physical Surface("xmin") = {out[5]};
Physical Surface("front_back") = {1, out[0]};
Physical Volume("fluid") = {out[1]};
