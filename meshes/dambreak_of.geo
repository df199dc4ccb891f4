// The interFoam damBreak tutorial's mesh (OpenFOAM tutorials/multiphase/interFoam/laminar/
// damBreak, blockMeshDict with scale 0.146): a 0.584 m square tank with an obstacle
// 0.024 m wide and 0.048 m high on the floor, one cell (0.0146 m) thick; five
// transfinite blocks with the tutorial's counts times R (R = 1: 2268 cells, R = 2: 9072,
// the peer script's "fine"). Patches: leftWall, rightWall, lowerWall (floor and obstacle),
// atmosphere (top), front_back.
DefineConstant[ R = {1, Name "R"} ];
SetFactory("Built-in");
s = 0.146;
x1 = 2 * s; x2 = 2.16438 * s; x3 = 4 * s; y1 = 0.32876 * s; y2 = 4 * s; dz = 0.1 * s;
Point(1) = {0, 0, 0}; Point(2) = {x1, 0, 0}; Point(3) = {x2, 0, 0}; Point(4) = {x3, 0, 0};
Point(5) = {0, y1, 0}; Point(6) = {x1, y1, 0}; Point(7) = {x2, y1, 0}; Point(8) = {x3, y1, 0};
Point(9) = {0, y2, 0}; Point(10) = {x1, y2, 0}; Point(11) = {x2, y2, 0}; Point(12) = {x3, y2, 0};
Line(1) = {1, 2}; Line(2) = {3, 4};
Line(3) = {5, 6}; Line(4) = {6, 7}; Line(5) = {7, 8};
Line(6) = {9, 10}; Line(7) = {10, 11}; Line(8) = {11, 12};
Line(9) = {1, 5}; Line(10) = {2, 6}; Line(11) = {3, 7}; Line(12) = {4, 8};
Line(13) = {5, 9}; Line(14) = {6, 10}; Line(15) = {7, 11}; Line(16) = {8, 12};
Transfinite Curve{1, 3, 6} = 23 * R + 1;
Transfinite Curve{2, 5, 8} = 19 * R + 1;
Transfinite Curve{4, 7} = 4 * R + 1;
Transfinite Curve{9, 10, 11, 12} = 8 * R + 1;
Transfinite Curve{13, 14, 15, 16} = 42 * R + 1;
Curve Loop(1) = {1, 10, -3, -9}; Plane Surface(1) = {1};
Curve Loop(2) = {2, 12, -5, -11}; Plane Surface(2) = {2};
Curve Loop(3) = {3, 14, -6, -13}; Plane Surface(3) = {3};
Curve Loop(4) = {4, 15, -7, -14}; Plane Surface(4) = {4};
Curve Loop(5) = {5, 16, -8, -15}; Plane Surface(5) = {5};
Transfinite Surface{1, 2, 3, 4, 5};
Recombine Surface{1, 2, 3, 4, 5};
// Per surface: top, volume, then the sides in the order of its curve loop.
out[] = Extrude {0, 0, dz} { Surface{1, 2, 3, 4, 5}; Layers{1}; Recombine; };
Physical Surface("leftWall") = {out[5], out[17]};
Physical Surface("rightWall") = {out[9], out[27]};
Physical Surface("lowerWall") = {out[2], out[3], out[8], out[11], out[20]};
Physical Surface("atmosphere") = {out[16], out[22], out[28]};
Physical Surface("front_back") = {1, 2, 3, 4, 5, out[0], out[6], out[12], out[18], out[24]};
Physical Volume("fluid") = {out[1], out[7], out[13], out[19], out[25]};
