// tet_box.geo (unit cube, unstructured tetrahedra of target size h = 1/N) with the surface
// meshes of opposite faces declared periodic (gmsh `Periodic Surface`: the triangles of
// xmax are those of xmin translated by (1, 0, 0), and so on), so the patch pairs
// xmin/xmax, ymin/ymax and zmin/zmax can be made periodic (`Mesh::read_periodic`).
// Plain tet_box is not: its opposite faces are meshed independently.
// gmsh -3 periodic_tet_box.geo -setnumber N 16 -format msh41 -o periodic_tet_box_16.msh
DefineConstant[ N = {8, Min 1, Name "N"} ];  // cells per unit length

SetFactory("Built-in");
Point(1) = {0, 0, 0};
Point(2) = {1, 0, 0};
Point(3) = {1, 1, 0};
Point(4) = {0, 1, 0};
Point(5) = {0, 0, 1};
Point(6) = {1, 0, 1};
Point(7) = {1, 1, 1};
Point(8) = {0, 1, 1};

Line(1) = {1, 2};  Line(2) = {4, 3};  Line(3) = {5, 6};  Line(4) = {8, 7};   // along x
Line(5) = {1, 4};  Line(6) = {2, 3};  Line(7) = {5, 8};  Line(8) = {6, 7};   // along y
Line(9) = {1, 5};  Line(10) = {2, 6}; Line(11) = {3, 7}; Line(12) = {4, 8};  // along z

Curve Loop(1) = {5, 12, -7, -9};   Plane Surface(1) = {1};  // x = 0
Curve Loop(2) = {6, 11, -8, -10};  Plane Surface(2) = {2};  // x = 1
Curve Loop(3) = {1, 10, -3, -9};   Plane Surface(3) = {3};  // y = 0
Curve Loop(4) = {2, 11, -4, -12};  Plane Surface(4) = {4};  // y = 1
Curve Loop(5) = {1, 6, -2, -5};    Plane Surface(5) = {5};  // z = 0
Curve Loop(6) = {3, 8, -4, -7};    Plane Surface(6) = {6};  // z = 1

Surface Loop(1) = {1, 2, 3, 4, 5, 6};
Volume(1) = {1};

// Uniform size everywhere: edges split into exactly N segments, no curvature refinement.
Transfinite Curve{1:12} = N + 1;
Mesh.MeshSizeMin = 1 / N;
Mesh.MeshSizeMax = 1 / N;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.Algorithm = 6;     // 2D: Frontal-Delaunay
Mesh.Algorithm3D = 1;   // 3D: Delaunay
Mesh.Optimize = 1;
Mesh.OptimizeThreshold = 0.7;  // also improve elements of quality < 0.7 (default 0.3)
Mesh.RandomSeed = 1;

// Target = source translated: xmax is xmin moved by +x, etc.
Periodic Surface{2} = {1} Translate{1, 0, 0};
Periodic Surface{4} = {3} Translate{0, 1, 0};
Periodic Surface{6} = {5} Translate{0, 0, 1};

Physical Surface("xmin", 1) = {1};
Physical Surface("xmax", 2) = {2};
Physical Surface("ymin", 3) = {3};
Physical Surface("ymax", 4) = {4};
Physical Surface("zmin", 5) = {5};
Physical Surface("zmax", 6) = {6};
Physical Volume("fluid", 7) = {1};
