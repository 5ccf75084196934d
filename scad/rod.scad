// LibFile: rod.scad
//   The rod between the two holders' anchors.

// Module: rod()
// Synopsis: A cylinder from one point to another.
// Arguments:
//   from = start point [x, y, z], mm. Default: [0, 0, 0]
//   to = end point [x, y, z], mm (must differ from `from`). Default: [0, 0, 50]
//   r = rod radius, mm (> 0). Default: 5
//   ---
//   fn = facets around the rod (3 to 256). Default: 48
module rod(from = [0, 0, 0], to = [0, 0, 50], r = 5, fn = 48) {
    d = to - from;
    len = norm(d);
    assert(len > 1e-6, "rod: from and to must be different points");
    assert(r > 0, str("rod: r must be positive, got ", r));
    assert(fn >= 3 && fn <= 256, str("rod: fn must be in [3, 256], got ", fn));
    translate(from)
        rotate([0, acos(d[2] / len), atan2(d[1], d[0])])
            cylinder(h = len, r = r, $fn = fn);
}
