// autoconnect assembly c01 for job "<built-in job>" (seed 1)
// Units: millimetres (lengths), degrees (angles). Loads were sized in kg, N, N*m, MPa.
// Holder A grips "bottle", holder B grips "frame_tube"; a rod joins them.
// Open in OpenSCAD and change the values in the Customizer; re-render with
//   autoconnect render assembly.scad --out connector.stl [-D name=value]
// The holder library is in ../lib (use <...> below); the optimised set is in assembly.json.

/* [Holder A: strap_pipe_clamp on bottle] */
// Fit: the object's diameter (mm); fitted to bottle
a_pipe_d = 70; // [10:0.1:150]
// Width of the strap; the saddle is strap_w + 6 mm long (3 mm walls, PLA >= 1.6 mm). (mm); optimised
a_strap_w = 8; // [8:1:30]

/* [Holder B: strap_pipe_clamp on frame_tube] */
// Fit: the object's diameter (mm); fitted to frame_tube
b_pipe_d = 35; // [10:0.1:150]
// Width of the strap; the saddle is strap_w + 6 mm long (3 mm walls, PLA >= 1.6 mm). (mm); optimised
b_strap_w = 23.375406; // [8:1:30]

/* [Rod] */
// Rod radius (mm); the load needs at least 3.88459 mm
rod_r = 3.88459; // [2:0.1:20]
// Round parts: number of fragments
fragments = 48; // [12:4:128]

/* [Hidden] */
use <../lib/holders/strap_pipe_clamp.scad>
use <../lib/rod.scad>
// Depth the rod ends sink into the parts they join (mm); on a shell or printed part the rod
// ends in a ball of its radius that sinks this deep along the surface normal.
rod_embed = 1.5;
a_pose = [[0, 1, 0, 0], [-1, 0, 0, 70], [0, 0, 1, 0], [0, 0, 0, 1]];
a_anchor = strap_pipe_clamp_anchor(pipe_d = a_pipe_d, strap_w = a_strap_w);
a_end = _ac_point(a_pose, a_anchor[0]) - rod_embed * _ac_dir(a_pose, a_anchor[1]);
b_pose = [[0, -0.894427, 0.447214, 16.844761], [1, 0, 0, 0], [0, 0.447214, 0.894427, 33.689521], [0, 0, 0, 1]];
b_anchor = strap_pipe_clamp_anchor(pipe_d = b_pipe_d, strap_w = b_strap_w);
b_end = _ac_point(b_pose, b_anchor[0]) - rod_embed * _ac_dir(b_pose, b_anchor[1]);

function _ac_point(m, p) = [for (i = [0:2]) m[i] * [p[0], p[1], p[2], 1]];
function _ac_dir(m, d) = [for (i = [0:2]) [m[i][0], m[i][1], m[i][2]] * d];

connector();

// The whole print: both holders and the rod, as one part.
module connector() {
    union() {
        multmatrix(a_pose) strap_pipe_clamp(pipe_d = a_pipe_d, strap_w = a_strap_w, fn = fragments);
        multmatrix(b_pose) strap_pipe_clamp(pipe_d = b_pipe_d, strap_w = b_strap_w, fn = fragments);
        rod(a_end, b_end, rod_r, fn = fragments);
    }
}
