// LibFile: holders/strap_pipe_clamp.scad
//   A saddle that sits on a pipe and is tied to it by a strap (hook-and-loop strap, or a zip tie
//   for narrow straps) threaded through a tunnel in the saddle block. Local frame: pipe axis =
//   +z, pipe centre at the origin, the saddle spans z in [-width/2, width/2] with
//   width = strap_w + 6 and sits on the +x side of the pipe; the rod attaches on top of the
//   block (+x). Prints as one part, block up. PLA, 0.4 mm nozzle: walls >= 1.6 mm (here 3 mm).

// Module: strap_pipe_clamp()
// Synopsis: 120-degree saddle with a strap tunnel; rod face on +x.
// Arguments:
//   pipe_d = outer diameter of the pipe, mm (fit from the cylinder; 10 to 150). Default: 25
//   strap_w = width of the strap the tunnel takes, mm (8 to 30). Default: 20
//   ---
//   fn = facets of the saddle circles (16 to 256). Default: 48
// Named anchors:
//   rod = centre of the block's top face, pointing +x (see strap_pipe_clamp_anchor()).
module strap_pipe_clamp(pipe_d = 25, strap_w = 20, fn = 48) {
    assert(_stc_ok(pipe_d, strap_w, fn));
    wall = 3;
    r_in = pipe_d / 2;
    r_out = r_in + wall;
    big = 2 * r_out + 20;
    yb = 6 + 0.2 * r_in;                // half-width of the block across the pipe
    x_top = r_out + 6;                  // 0.5 floor gap + 2.5 tunnel + 3 roof
    difference() {
        linear_extrude(height = strap_w + 2 * wall, center = true)
            union() {
                intersection() {
                    difference() {
                        circle(r = r_out, $fn = fn);
                        circle(r = r_in, $fn = fn);
                    }
                    polygon([[0, 0], [big, big * tan(60)], [big, -big * tan(60)]]);
                }
                translate([r_in + wall / 2, -yb]) square([x_top - (r_in + wall / 2), 2 * yb]);
            }
        linear_extrude(height = strap_w, center = true)
            translate([r_out + 0.5, -big]) square([2.5, 2 * big]);
    }
}

// Function: strap_pipe_clamp_anchor()
// Synopsis: [pos, dir] where the rod attaches: centre of the block's top face, pointing +x.
// Arguments: same as strap_pipe_clamp().
function strap_pipe_clamp_anchor(pipe_d = 25, strap_w = 20, fn = 48) =
    assert(_stc_ok(pipe_d, strap_w, fn))
    [[pipe_d / 2 + 9, 0, 0], [1, 0, 0]];

function _stc_ok(pipe_d, strap_w, fn) =
    assert(pipe_d >= 10 && pipe_d <= 150, str("strap_pipe_clamp: pipe_d must be in [10, 150] mm, got ", pipe_d))
    assert(strap_w >= 8 && strap_w <= 30, str("strap_pipe_clamp: strap_w must be in [8, 30] mm, got ", strap_w))
    assert(fn >= 16 && fn <= 256, str("strap_pipe_clamp: fn must be in [16, 256], got ", fn))
    true;
