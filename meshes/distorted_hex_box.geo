// Structured hexahedra on a skewed, twisted hexahedral block: every cell is a non-orthogonal,
// non-parallelepiped hex with mildly warped faces; cell sizes also grow geometrically along
// the first block direction. Refines self-similarly: the mesh for N is the image of the
// uniform N^3 grid of the reference cube under one fixed map (trilinear corner map composed
// with an exponential stretch along u), so level 2N nests level N exactly.
// gmsh -3 distorted_hex_box.geo -setnumber N 16 -format msh41 -o distorted_hex_box_16.msh
DefineConstant[ N = {8, Min 1, Name "N"} ];  // cells per unit length (per block edge)
G = 2;            // ratio of last to first cell length along u, in the limit N -> inf
r = G^(1 / N);    // per-cell growth ratio: r(2N)^2 = r(N), so levels nest

SetFactory("Built-in");
// Corners in gmsh hex order: (u,v,w) = (0,0,0) (1,0,0) (1,1,0) (0,1,0) then w = 1.
Point(1) = {0.00, 0.00, 0.00};
Point(2) = {1.00, 0.20, 0.10};
Point(3) = {1.20, 1.10, -0.10};
Point(4) = {0.15, 0.90, 0.05};
Point(5) = {0.20, -0.10, 1.00};
Point(6) = {1.10, 0.10, 0.90};
Point(7) = {1.30, 1.20, 1.15};
Point(8) = {0.30, 1.00, 1.10};

// All lines of one direction run from the low to the high reference coordinate, so one
// Progression applies the same way to the four of them.
Line(1) = {1, 2};  Line(2) = {4, 3};  Line(3) = {5, 6};  Line(4) = {8, 7};   // along u
Line(5) = {1, 4};  Line(6) = {2, 3};  Line(7) = {5, 8};  Line(8) = {6, 7};   // along v
Line(9) = {1, 5};  Line(10) = {2, 6}; Line(11) = {3, 7}; Line(12) = {4, 8};  // along w

// Non-planar four-sided faces: built-in "Surface" is the bilinear (Coons) patch.
Curve Loop(1) = {5, 12, -7, -9};   Surface(1) = {1};  // u = 0
Curve Loop(2) = {6, 11, -8, -10};  Surface(2) = {2};  // u = 1
Curve Loop(3) = {1, 10, -3, -9};   Surface(3) = {3};  // v = 0
Curve Loop(4) = {2, 11, -4, -12};  Surface(4) = {4};  // v = 1
Curve Loop(5) = {1, 6, -2, -5};    Surface(5) = {5};  // w = 0
Curve Loop(6) = {3, 8, -4, -7};    Surface(6) = {6};  // w = 1

Surface Loop(1) = {1, 2, 3, 4, 5, 6};
Volume(1) = {1};

Transfinite Curve{1:4} = N + 1 Using Progression r;
Transfinite Curve{5:12} = N + 1;
Transfinite Surface{1:6};
Recombine Surface{1:6};
Transfinite Volume{1} = {1, 2, 3, 4, 5, 6, 7, 8};

// Block faces carry the cube's patch names (u = 0 is "xmin", ...).
Physical Surface("xmin", 1) = {1};
Physical Surface("xmax", 2) = {2};
Physical Surface("ymin", 3) = {3};
Physical Surface("ymax", 4) = {4};
Physical Surface("zmin", 5) = {5};
Physical Surface("zmax", 6) = {6};
Physical Volume("fluid", 7) = {1};
