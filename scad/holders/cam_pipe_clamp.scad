// LibFile: holders/cam_pipe_clamp.scad
//   A split ring closed by a quick-release cam lever. Local frame: pipe axis = +z, pipe centre
//   at the origin, the ring spans z in [-width/2, width/2]; the split and its two ears face -x,
//   the rod pad sits on +x. Two printed parts: the ring and the cam lever (drawn in its closed
//   position, 0.5 mm off the ear where the washer goes). Hardware: one M4 bolt along y through
//   the ears' square holes, screwed into an 8 mm M4 barrel nut (cross dowel) that is the lever's
//   pivot. Swinging the lever 90 degrees from open to closed pulls the ears together by cam_e.
//   PLA, 0.4 mm nozzle: walls >= 1.6 mm.

// Module: cam_pipe_clamp()
// Synopsis: Split ring with bolt ears and an eccentric cam lever; rod pad on +x.
// Arguments:
//   pipe_d = outer diameter of the pipe, mm (fit from the cylinder; 10 to 120). Default: 25
//   wall_t = radial wall of the ring and thickness of each ear and lever cheek, mm (2 to 8). Default: 3
//   width = ring length along the pipe axis, mm (10 to 40). Default: 15
//   cam_e = eccentricity of the cam lobe = closing stroke of the ears, mm (0.8 to 2; the first 0.63 mm take up the slide fit). Default: 1
//   ---
//   fn = facets of the circles (16 to 256). Default: 48
// Named anchors:
//   rod = centre of the flat rod pad on +x, pointing +x (see cam_pipe_clamp_anchor()).
module cam_pipe_clamp(pipe_d = 25, wall_t = 3, width = 15, cam_e = 1, fn = 48) {
    assert(_cpc_ok(pipe_d, wall_t, width, cam_e, fn));
    r_in = pipe_d / 2 + 0.1;            // slide fit; the cam takes up the 0.1 mm
    r_out = r_in + wall_t;
    gap = cam_e + 1;                    // split gap, larger than the stroke
    ear_l = 16;
    ear_x0 = -(r_out + ear_l);
    ear_x1 = -(r_in + wall_t / 2);
    ear_y = gap / 2 + wall_t;           // outer face of each ear
    bolt_x = -(r_out + ear_l / 2);
    hole = 4.5;                         // square bolt hole, bridges without support
    pad_w = _cpc_pad_w(r_out);
    big = 2 * r_out + ear_l + 10;
    // Ring with ears.
    difference() {
        linear_extrude(height = width, center = true)
            difference() {
                union() {
                    circle(r = r_out, $fn = fn);
                    translate([ear_x0, -ear_y]) square([ear_x1 - ear_x0, 2 * ear_y]);
                    translate([r_in + wall_t / 2, -pad_w / 2]) square([r_out + wall_t - (r_in + wall_t / 2), pad_w]);
                }
                circle(r = r_in, $fn = fn);
                translate([-big, -gap / 2]) square([big - r_in + 1, gap]);
            }
        linear_extrude(height = hole, center = true)
            translate([bolt_x - hole / 2, -big]) square([hole, 2 * big]);
    }
    // Cam lever, closed: lobe centre cam_e below the pivot, handle along -x.
    rc = 8;                             // lobe radius
    piv = [bolt_x, ear_y + 0.5 + rc + cam_e];
    lever_t = 5 + 2 * wall_t;
    difference() {
        linear_extrude(height = lever_t, center = true)
            hull() {
                translate([piv[0], piv[1] - cam_e]) circle(r = rc, $fn = fn);
                translate([piv[0] - 40, piv[1]]) circle(r = 4, $fn = fn);
            }
        linear_extrude(height = lever_t + 2, center = true)
            translate(piv) circle(r = 4.1, $fn = fn);
        linear_extrude(height = 5, center = true)
            translate([piv[0], piv[1] - cam_e]) circle(r = rc + 1, $fn = fn);
    }
}

// Function: cam_pipe_clamp_anchor()
// Synopsis: [pos, dir] where the rod attaches: centre of the +x pad, pointing +x.
// Arguments: same as cam_pipe_clamp().
function cam_pipe_clamp_anchor(pipe_d = 25, wall_t = 3, width = 15, cam_e = 1, fn = 48) =
    assert(_cpc_ok(pipe_d, wall_t, width, cam_e, fn))
    [[pipe_d / 2 + 0.1 + 2 * wall_t, 0, 0], [1, 0, 0]];

function _cpc_pad_w(r_out) = min(12, r_out);

function _cpc_ok(pipe_d, wall_t, width, cam_e, fn) =
    assert(pipe_d >= 10 && pipe_d <= 120, str("cam_pipe_clamp: pipe_d must be in [10, 120] mm, got ", pipe_d))
    assert(wall_t >= 2 && wall_t <= 8, str("cam_pipe_clamp: wall_t must be in [2, 8] mm (PLA needs >= 1.6 mm walls, the ears >= 2 mm), got ", wall_t))
    assert(width >= 10 && width <= 40, str("cam_pipe_clamp: width must be in [10, 40] mm (the ears hold a 4.5 mm bolt hole), got ", width))
    assert(cam_e >= 0.8 && cam_e <= 2, str("cam_pipe_clamp: cam_e must be in [0.8, 2] mm, got ", cam_e))
    assert(fn >= 16 && fn <= 256, str("cam_pipe_clamp: fn must be in [16, 256], got ", fn))
    true;
