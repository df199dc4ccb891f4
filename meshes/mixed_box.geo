// Unit cube [0,1]^3 with all four cell kinds:
//   z in [0, 1/2]                : prisms, N/2 layers extruded from a triangulated z = 1/2 face
//   z in [1/2, 3/4]              : tetrahedra
//   z in [3/4, 1], x in [0, 1/2] : hexahedra (transfinite N/2 x N x N/4 block)
//   z in [3/4, 1], x in [1/2, 1] : tetrahedra
// gmsh's 3D Delaunay inserts pyramids on the tetrahedral side of the two quad-meshed
// interfaces of the hex block (z = 3/4, x < 1/2 and x = 1/2, z > 3/4). N must be a multiple
// of 4. Unstructured parts have target size 1/N.
// gmsh -3 mixed_box.geo -setnumber N 16 -format msh41 -o mixed_box_16.msh
DefineConstant[ N = {8, Min 4, Step 4, Name "N"} ];  // cells per unit length
If (N % 4 != 0)
  Error("mixed_box.geo: N = %g must be a multiple of 4", N);
EndIf

SetFactory("Built-in");
// Upper half, built explicitly as 2 x 2 boxes (i: x in [i/2, (i+1)/2], k: z in
// [1/2 + k/4, 3/4 + k/4]). Point (i, j, k) is at (i/2, j, 1/2 + k/4).
For k In {0:2}
  For j In {0:1}
    For i In {0:2}
      Point(1 + i + 3 * j + 6 * k) = {i / 2, j, 0.5 + k / 4};
    EndFor
  EndFor
EndFor
For k In {0:2}
  For j In {0:1}
    For i In {0:1}  // x-lines
      Line(100 + i + 2 * j + 4 * k) = {1 + i + 3 * j + 6 * k, 2 + i + 3 * j + 6 * k};
    EndFor
  EndFor
  For i In {0:2}    // y-lines
    Line(200 + i + 3 * k) = {1 + i + 6 * k, 4 + i + 6 * k};
  EndFor
EndFor
For k In {0:1}
  For j In {0:1}
    For i In {0:2}  // z-lines
      Line(300 + i + 3 * j + 6 * k) = {1 + i + 3 * j + 6 * k, 7 + i + 3 * j + 6 * k};
    EndFor
  EndFor
EndFor
For k In {0:2}      // z = const faces
  For i In {0:1}
    Curve Loop(1000 + i + 2 * k) = {100 + i + 4 * k, 201 + i + 3 * k,
                                    -(102 + i + 4 * k), -(200 + i + 3 * k)};
    Plane Surface(1000 + i + 2 * k) = {1000 + i + 2 * k};
  EndFor
EndFor
For k In {0:1}      // y = const faces
  For j In {0:1}
    For i In {0:1}
      Curve Loop(2000 + i + 2 * j + 4 * k) = {100 + i + 2 * j + 4 * k, 301 + i + 3 * j + 6 * k,
                                              -(104 + i + 2 * j + 4 * k),
                                              -(300 + i + 3 * j + 6 * k)};
      Plane Surface(2000 + i + 2 * j + 4 * k) = {2000 + i + 2 * j + 4 * k};
    EndFor
  EndFor
  For i In {0:2}    // x = const faces
    Curve Loop(3000 + i + 3 * k) = {200 + i + 3 * k, 303 + i + 6 * k,
                                    -(203 + i + 3 * k), -(300 + i + 6 * k)};
    Plane Surface(3000 + i + 3 * k) = {3000 + i + 3 * k};
  EndFor
EndFor
For k In {0:1}
  For i In {0:1}
    Surface Loop(11 + i + 2 * k) = {1000 + i + 2 * k, 1002 + i + 2 * k, 2000 + i + 4 * k,
                                    2002 + i + 4 * k, 3000 + i + 3 * k, 3001 + i + 3 * k};
    Volume(11 + i + 2 * k) = {11 + i + 2 * k};
  EndFor
EndFor

// Hex block: volume 13 (i = 0, k = 1).
Transfinite Curve{104, 106, 108, 110} = N / 2 + 1;
Transfinite Curve{203, 204, 206, 207} = N + 1;
Transfinite Curve{306, 307, 309, 310} = N / 4 + 1;
Transfinite Surface{1002, 1004, 2004, 2006, 3003, 3004};
Recombine Surface{1002, 1004, 2004, 2006, 3003, 3004};
Transfinite Volume{13} = {7, 8, 11, 10, 13, 14, 17, 16};

// Lower half: prisms extruded downwards from the triangulated z = 1/2 faces.
Extrude {0, 0, -0.5} { Surface{1000, 1001}; Layers{N / 2}; Recombine; }

// Uniform size h = 1/N in the unstructured parts.
Mesh.MeshSizeMin = 1 / N;
Mesh.MeshSizeMax = 1 / N;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.Algorithm = 6;     // 2D: Frontal-Delaunay
Mesh.Algorithm3D = 1;   // 3D: Delaunay (the only 3D algorithm here that makes pyramids)
Mesh.Optimize = 1;
Mesh.OptimizeThreshold = 0.7;
Mesh.RandomSeed = 4;  // seeds 1-5 give valid meshes for N = 4..32 with gmsh 4.8.4; 4 the best-shaped

e = 1e-6;
Physical Surface("xmin", 1) = Surface In BoundingBox{-e, -e, -e, e, 1 + e, 1 + e};
Physical Surface("xmax", 2) = Surface In BoundingBox{1 - e, -e, -e, 1 + e, 1 + e, 1 + e};
Physical Surface("ymin", 3) = Surface In BoundingBox{-e, -e, -e, 1 + e, e, 1 + e};
Physical Surface("ymax", 4) = Surface In BoundingBox{-e, 1 - e, -e, 1 + e, 1 + e, 1 + e};
Physical Surface("zmin", 5) = Surface In BoundingBox{-e, -e, -e, 1 + e, 1 + e, e};
Physical Surface("zmax", 6) = Surface In BoundingBox{-e, -e, 1 - e, 1 + e, 1 + e, 1 + e};
Physical Volume("fluid", 7) = Volume{:};
