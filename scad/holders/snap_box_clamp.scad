// LibFile: holders/snap_box_clamp.scad
//   A U-shaped clip that snaps over a rectangular bar. Local frame: bar axis = +z, bar
//   cross-section centred on the origin (x in +-box_w/2, y in +-box_h/2); the clip's back lies
//   on +y, its two arms run down the bar's sides and end in snap lips (retention face at 45
//   degrees, lead-in face at 30 degrees from the push direction) that hook under the bar's -y
//   face. The clip spans z in [-width/2, width/2]. The arms are drawn `squeeze` inside the
//   bar's sides, so they press on them (friction against sliding); 0.15 mm clearance above
//   and below so the lips engage. Prints as one part lying on its side (z up).
//   PLA, 0.4 mm nozzle: walls >= 1.6 mm.

// Module: snap_box_clamp()
// Synopsis: U-clip with hooked snap lips for a rectangular bar; rod face on +y.
// Arguments:
//   box_w = bar width along local x, mm (fit from the prism; 10 to 100). Default: 20
//   box_h = bar height along local y, mm (fit from the prism; 5 to 100). Default: 20
//   wall_t = thickness of the back and both arms, mm (1.6 to 6). Default: 2.5
//   width = clip length along the bar, mm (5 to 50). Default: 15
//   lip_d = how far each lip reaches under the bar, mm (0.4 to 3). Default: 1.2
//   squeeze = interference of each arm with the bar's side, mm (0 to 1); the arms are drawn that far inside. Default: 0.3
// Named anchors:
//   rod = centre of the back's outer face, pointing +y (see snap_box_clamp_anchor()).
module snap_box_clamp(box_w = 20, box_h = 20, wall_t = 2.5, width = 15, lip_d = 1.2, squeeze = 0.3) {
    assert(_sbc_ok(box_w, box_h, wall_t, width, lip_d, squeeze));
    ix = box_w / 2 - squeeze;           // arms pre-bent against the sides
    iy = box_h / 2 + 0.15;
    yb = -iy - lip_d;                    // lip tip, 45 degree retention face
    yc = yb - lip_d / tan(30);           // arm end, below the lead-in face
    linear_extrude(height = width, center = true)
        union() {
            translate([-ix - wall_t, iy]) square([2 * (ix + wall_t), wall_t]);
            _sbc_arm(ix, iy, yb, yc, wall_t, lip_d);
            mirror([1, 0]) _sbc_arm(ix, iy, yb, yc, wall_t, lip_d);
        }
}

// Function: snap_box_clamp_anchor()
// Synopsis: [pos, dir] where the rod attaches: centre of the back's outer face, pointing +y.
// Arguments: same as snap_box_clamp().
function snap_box_clamp_anchor(box_w = 20, box_h = 20, wall_t = 2.5, width = 15, lip_d = 1.2, squeeze = 0.3) =
    assert(_sbc_ok(box_w, box_h, wall_t, width, lip_d, squeeze))
    [[0, box_h / 2 + 0.15 + wall_t, 0], [0, 1, 0]];

// The +x arm with its lip (2-D).
module _sbc_arm(ix, iy, yb, yc, wall_t, lip_d) {
    translate([ix, yc]) square([wall_t, iy + wall_t - yc]);
    polygon([[ix, -iy], [ix - lip_d, yb], [ix, yc]]);
}

function _sbc_ok(box_w, box_h, wall_t, width, lip_d, squeeze) =
    assert(box_w >= 10 && box_w <= 100, str("snap_box_clamp: box_w must be in [10, 100] mm, got ", box_w))
    assert(box_h >= 5 && box_h <= 100, str("snap_box_clamp: box_h must be in [5, 100] mm, got ", box_h))
    assert(wall_t >= 1.6 && wall_t <= 6, str("snap_box_clamp: wall_t must be in [1.6, 6] mm (PLA needs >= 1.6 mm walls), got ", wall_t))
    assert(width >= 5 && width <= 50, str("snap_box_clamp: width must be in [5, 50] mm, got ", width))
    assert(lip_d >= 0.4 && lip_d <= 3, str("snap_box_clamp: lip_d must be in [0.4, 3] mm, got ", lip_d))
    assert(squeeze >= 0 && squeeze <= 1, str("snap_box_clamp: squeeze must be in [0, 1] mm, got ", squeeze))
    true;
