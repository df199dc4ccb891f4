// Unit square [0,1]^2 of unstructured triangles of size 1/N (Frontal-Delaunay), extruded one
// layer of thickness 1/N in z into prisms. Patches: walls (x = 0, x = 1, y = 0, y = 1),
// front_back (z = 0 and z = 1/N).
DefineConstant[ N = {32, Name "N"} ];
SetFactory("Built-in");
h = 1 / N;
Point(1) = {0, 0, 0, h}; Point(2) = {1, 0, 0, h}; Point(3) = {1, 1, 0, h}; Point(4) = {0, 1, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Mesh.Algorithm = 6;
out[] = Extrude {0, 0, h} { Surface{1}; Layers{1}; Recombine; };
Physical Surface("walls") = {out[2], out[3], out[4], out[5]};
Physical Surface("front_back") = {1, out[0]};
Physical Volume("fluid") = {out[1]};
