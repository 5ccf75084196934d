// LibFile: holders/suction_cup.scad
//   A suction cup: a shallow dome with a flat sealing rim and a stem on top. Local frame: the
//   flat surface is z = 0, the cup sits on it with the object side at z > 0, the footprint is
//   centred on the origin and the stem top carries the rod (+z). One part; print it in TPU
//   (95A or softer) so the rim seals. Walls >= 1.6 mm (0.4 mm nozzle).

// Module: suction_cup()
// Synopsis: Dome-shaped suction cup with a sealing rim and a 10 mm stem; rod on the stem top.
// Arguments:
//   cup_d = outer diameter of the cup, mm (30 to 100). Default: 50
//   skirt_t = thickness of the dome skirt, mm (1.6 to 5). Default: 2.5
//   rim_w = radial width of the flat sealing rim, mm (2 to 6). Default: 4
//   ---
//   fn = facets around the axis (16 to 256). Default: 48
// Named anchors:
//   rod = centre of the stem's top face, pointing +z (see suction_cup_anchor()).
module suction_cup(cup_d = 50, skirt_t = 2.5, rim_w = 4, fn = 48) {
    assert(_suc_ok(cup_d, skirt_t, rim_w, fn));
    r = cup_d / 2;
    hd = 0.18 * cup_d;                  // cavity depth
    z_top = _suc_top(cup_d, skirt_t);
    rotate_extrude($fn = fn)
        polygon([
            [0, hd], [0.5 * r, 0.7 * hd], [r - rim_w, 0], [r, 0], [r, 0.6 * skirt_t],
            [r - rim_w, skirt_t], [0.5 * r, 0.7 * hd + skirt_t], [5, hd + skirt_t],
            [5, z_top], [0, z_top]
        ]);
}

// Function: suction_cup_anchor()
// Synopsis: [pos, dir] where the rod attaches: centre of the stem top, pointing +z.
// Arguments: same as suction_cup().
function suction_cup_anchor(cup_d = 50, skirt_t = 2.5, rim_w = 4, fn = 48) =
    assert(_suc_ok(cup_d, skirt_t, rim_w, fn))
    [[0, 0, _suc_top(cup_d, skirt_t)], [0, 0, 1]];

function _suc_top(cup_d, skirt_t) = 0.18 * cup_d + skirt_t + 10;

function _suc_ok(cup_d, skirt_t, rim_w, fn) =
    assert(cup_d >= 30 && cup_d <= 100, str("suction_cup: cup_d must be in [30, 100] mm, got ", cup_d))
    assert(skirt_t >= 1.6 && skirt_t <= 5, str("suction_cup: skirt_t must be in [1.6, 5] mm (walls >= 1.6 mm), got ", skirt_t))
    assert(rim_w >= 2 && rim_w <= 6, str("suction_cup: rim_w must be in [2, 6] mm, got ", rim_w))
    assert(fn >= 16 && fn <= 256, str("suction_cup: fn must be in [16, 256], got ", fn))
    true;
