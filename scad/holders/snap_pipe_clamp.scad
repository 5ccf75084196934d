// LibFile: holders/snap_pipe_clamp.scad
//   A C-shaped ring that snaps over a pipe. Local frame: pipe axis = +z, pipe centre at the
//   origin, the ring spans z in [-width/2, width/2]; the snap opening faces -x and the rod pad
//   sits on +x. Prints flat (z up) as one part, no supports. PLA, 0.4 mm nozzle: walls >= 1.6 mm.

// Module: snap_pipe_clamp()
// Synopsis: C-ring with lead-in snap lips that clips over a pipe; rod pad on +x.
// Arguments:
//   pipe_d = outer diameter of the pipe, mm (fit from the cylinder; 8 to 120). Default: 25
//   wall_t = radial wall thickness of the ring, mm (1.6 to 8). Default: 3
//   width = ring length along the pipe axis, mm (5 to 50). Default: 15
//   wrap_deg = angle the ring wraps around the pipe, degrees (200 to 300); the rest is the snap opening. Default: 240
//   interference = how much smaller the ring's inner radius is than the pipe's, mm (0 to 0.8). Default: 0.2
//   ---
//   fn = facets of the ring circles (16 to 256). Default: 48
// Named anchors:
//   rod = centre of the flat rod pad on +x, pointing +x (see snap_pipe_clamp_anchor()).
module snap_pipe_clamp(pipe_d = 25, wall_t = 3, width = 15, wrap_deg = 240, interference = 0.2, fn = 48) {
    assert(_spc_ok(pipe_d, wall_t, width, wrap_deg, interference, fn));
    r_in = pipe_d / 2 - interference;
    r_out = r_in + wall_t;
    half = 180 - wrap_deg / 2;          // half-angle of the opening around -x
    big = 2 * r_out + 10;
    lead = min(wall_t / 2, 1.5);        // 45 degree lead-in chamfer on each lip
    pad_w = _spc_pad_w(r_out);
    linear_extrude(height = width, center = true)
        difference() {
            union() {
                circle(r = r_out, $fn = fn);
                translate([r_in + wall_t / 2, -pad_w / 2]) square([r_out + wall_t - (r_in + wall_t / 2), pad_w]);
            }
            circle(r = r_in, $fn = fn);
            polygon([[0, 0], [-big, big * tan(half)], [-big, -big * tan(half)]]);
            rotate(180 - half) _spc_lead_in(r_in, lead);
            mirror([0, 1]) rotate(180 - half) _spc_lead_in(r_in, lead);
        }
}

// Function: snap_pipe_clamp_anchor()
// Synopsis: [pos, dir] where the rod attaches: centre of the +x pad, pointing +x.
// Arguments: same as snap_pipe_clamp().
function snap_pipe_clamp_anchor(pipe_d = 25, wall_t = 3, width = 15, wrap_deg = 240, interference = 0.2, fn = 48) =
    assert(_spc_ok(pipe_d, wall_t, width, wrap_deg, interference, fn))
    [[pipe_d / 2 - interference + 2 * wall_t, 0, 0], [1, 0, 0]];

// Chamfer triangle at a lip end lying along +x (material on the -y side).
module _spc_lead_in(r_in, lead) {
    polygon([[r_in + lead, 0], [r_in - 0.5, -lead - 0.5], [r_in - 0.5, lead + 0.5]]);
}

function _spc_pad_w(r_out) = min(12, r_out);

function _spc_ok(pipe_d, wall_t, width, wrap_deg, interference, fn) =
    assert(pipe_d >= 8 && pipe_d <= 120, str("snap_pipe_clamp: pipe_d must be in [8, 120] mm, got ", pipe_d))
    assert(wall_t >= 1.6 && wall_t <= 8, str("snap_pipe_clamp: wall_t must be in [1.6, 8] mm (PLA needs >= 1.6 mm walls), got ", wall_t))
    assert(width >= 5 && width <= 50, str("snap_pipe_clamp: width must be in [5, 50] mm, got ", width))
    assert(wrap_deg >= 200 && wrap_deg <= 300, str("snap_pipe_clamp: wrap_deg must be in [200, 300] degrees, got ", wrap_deg))
    assert(interference >= 0 && interference <= 0.8, str("snap_pipe_clamp: interference must be in [0, 0.8] mm, got ", interference))
    assert(fn >= 16 && fn <= 256, str("snap_pipe_clamp: fn must be in [16, 256], got ", fn))
    true;
