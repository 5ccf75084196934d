// LibFile: holders/toggle_clamp.scad
//   A C-clamp over a board edge, closed by an over-centre cam (toggle) lever. Local frame: the
//   board occupies z in [-board_t/2, board_t/2], its edge runs along x at y = 0 and the board
//   extends towards -y. The frame's spine stands 0.5 mm off the edge on +y, the lower jaw lies
//   flat under the board, the upper jaw ends in a fork whose pivot carries the lever; closing
//   the lever swings its lobe (eccentricity 1.2 mm) past dead centre onto the board and locks.
//   The frame spans x in [-width/2, width/2], the lever sits in the middle third. Two printed
//   parts (frame, lever) and an M3 screw as the pivot pin. PLA, 0.4 mm nozzle: walls >= 1.6 mm.

// Module: toggle_clamp()
// Synopsis: C-frame with a forked upper jaw and a cam lever that locks over centre; rod face on +y.
// Arguments:
//   board_t = thickness of the board at its edge, mm (fit from the box edge; 3 to 40). Default: 18
//   jaw_t = thickness of the jaws and the spine, mm (3 to 8). Default: 5
//   width = frame length along the edge, mm (12 to 40). Default: 20
//   reach = how far the jaws reach over the board from its edge, mm (10 to 50). Default: 25
//   ---
//   fn = facets of the circles (16 to 256). Default: 48
// Named anchors:
//   rod = centre of the spine's outer face, pointing +y (see toggle_clamp_anchor()).
module toggle_clamp(board_t = 18, jaw_t = 5, width = 20, reach = 25, fn = 48) {
    assert(_tgc_ok(board_t, jaw_t, width, reach, fn));
    c = 0.5;                            // spine clearance to the edge
    rc = 5;                             // lobe radius
    e = 1.2;                            // lobe eccentricity
    rp = 1.6;                           // M3 pivot hole
    rb = jaw_t / 2 + 1.5;               // pivot boss
    squeeze = 0.6;                      // lobe travel past touching the board
    v0 = board_t / 2 + rc + e - squeeze - jaw_t / 2;  // underside of the upper jaw
    vp = v0 + jaw_t / 2;                // pivot height
    up = -reach;                        // pivot position across the board
    vb = -board_t / 2 - jaw_t;          // frame bottom
    slot = width / 3;
    // The 2-D profiles are drawn in (u, v) = (y, z) and extruded along x.
    rotate([90, 0, 90]) {
        difference() {
            linear_extrude(height = width, center = true)
                union() {
                    translate([-reach, vb]) square([reach + c + jaw_t, jaw_t]);
                    translate([c, vb]) square([jaw_t, v0 + jaw_t - vb]);
                    translate([up, v0]) square([c + jaw_t - up, jaw_t]);
                    translate([up, vp]) circle(r = rb, $fn = fn);
                }
            linear_extrude(height = slot, center = true)
                translate([up - rb - 1, vp - rb - 1]) square([2 * rb + rc + 2, 2 * rb + 2]);
            linear_extrude(height = width + 2, center = true)
                translate([up, vp]) circle(r = rp, $fn = fn);
        }
        difference() {
            linear_extrude(height = slot - 0.6, center = true)
                hull() {
                    translate([up, vp - e]) circle(r = rc, $fn = fn);
                    translate([up - 30, vp + 1]) circle(r = 3, $fn = fn);
                }
            linear_extrude(height = width + 2, center = true)
                translate([up, vp]) circle(r = rp, $fn = fn);
        }
    }
}

// Function: toggle_clamp_anchor()
// Synopsis: [pos, dir] where the rod attaches: centre of the spine's outer face, pointing +y.
// Arguments: same as toggle_clamp().
function toggle_clamp_anchor(board_t = 18, jaw_t = 5, width = 20, reach = 25, fn = 48) =
    assert(_tgc_ok(board_t, jaw_t, width, reach, fn))
    let(vb = -board_t / 2 - jaw_t, vt = board_t / 2 + 5 + 1.2 - 0.6 + jaw_t / 2)
    [[0, 0.5 + jaw_t, (vb + vt) / 2], [0, 1, 0]];

function _tgc_ok(board_t, jaw_t, width, reach, fn) =
    assert(board_t >= 3 && board_t <= 40, str("toggle_clamp: board_t must be in [3, 40] mm, got ", board_t))
    assert(jaw_t >= 3 && jaw_t <= 8, str("toggle_clamp: jaw_t must be in [3, 8] mm (PLA needs >= 1.6 mm walls, the pivot boss >= 3 mm), got ", jaw_t))
    assert(width >= 12 && width <= 40, str("toggle_clamp: width must be in [12, 40] mm (the lever takes the middle third), got ", width))
    assert(reach >= 10 && reach <= 50, str("toggle_clamp: reach must be in [10, 50] mm, got ", reach))
    assert(fn >= 16 && fn <= 256, str("toggle_clamp: fn must be in [16, 256], got ", fn))
    true;
