// The octant [0, L]^3 of hexahedra: cubes of edge h = R / N in the core [0, c]^3
// (c >= core, a whole number of cells), then growing geometrically by the ratio r to
// the far faces (tensor product of one 1D distribution). For a drop of radius R at the
// origin with symmetry planes x, y, z = 0 and a far field at x, y, z = L
// (cases/evaporation/d2_sphere.toml). Patches xmin .. zmax.
DefineConstant[ N = {6, Name "N"}, R = {1, Name "R"}, L = {20, Name "L"},
                r = {1.2, Name "r"}, core = {1.5, Name "core"} ];
SetFactory("Built-in");
h = R / N;
nc = Ceil(core / h);
c = nc * h;
ng = Ceil(Log(1 + (L - c) * (r - 1) / (h * r)) / Log(r));
zs[] = {};
For i In {1:nc}
  zs[] += i * h;
EndFor
s = 0;
For k In {1:ng}
  s += h * r^k;
EndFor
f = (L - c) / s;
x = c;
For k In {1:ng}
  x += f * h * r^k;
  zs[] += x;
EndFor
cnt[] = {};
hts[] = {};
For i In {0:#zs[] - 1}
  cnt[] += 1;
  hts[] += zs[i] / L;
EndFor
Point(1) = {0, 0, 0};
ex[] = Extrude {L, 0, 0} { Point{1}; Layers{cnt[], hts[]}; };
ey[] = Extrude {0, L, 0} { Curve{ex[1]}; Layers{cnt[], hts[]}; Recombine; };
ez[] = Extrude {0, 0, L} { Surface{ey[1]}; Layers{cnt[], hts[]}; Recombine; };
e = 1e-6 * L;
Physical Surface("xmin") = Surface In BoundingBox{-e, -e, -e, e, L + e, L + e};
Physical Surface("xmax") = Surface In BoundingBox{L - e, -e, -e, L + e, L + e, L + e};
Physical Surface("ymin") = Surface In BoundingBox{-e, -e, -e, L + e, e, L + e};
Physical Surface("ymax") = Surface In BoundingBox{-e, L - e, -e, L + e, L + e, L + e};
Physical Surface("zmin") = Surface In BoundingBox{-e, -e, -e, L + e, L + e, e};
Physical Surface("zmax") = Surface In BoundingBox{-e, -e, L - e, L + e, L + e, L + e};
Physical Volume("fluid") = {ez[1]};
