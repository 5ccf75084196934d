//! Printed volume V(x) of each holder, matching the rendered module.
//!
//! Every holder in `scad/holders/` is built from prisms that share one extrusion axis: a 2-D
//! shape (regular `$fn`-gon, rectangle, triangle, hull of two `$fn`-gons) extruded over an
//! interval. A solid is kept as a signed sum of convex prisms (indicator-function algebra):
//! `A ∪ B = A + B − A∩B`, `A − B = A − A∩B`, and the intersection of two convex prisms is the
//! Sutherland–Hodgman clip of their polygons times the overlap of their intervals. The volume is
//! then exact for the same faceted geometry OpenSCAD renders. The suction cup is a
//! `rotate_extrude`, whose faceted volume is `2 c ∬ r dA` with `c = (n/2) sin(2π/n)`.
//!
//! Argument order everywhere: the fit values, then the design parameters, exactly as the
//! `.scad` module takes them (see `data/holders.toml`).

use super::HolderKind;

/// The `fn` (facet count) the library uses unless told otherwise.
pub const DEFAULT_FN: u32 = 48;

/// Printed volume in mm³ of holder `kind` with fit values `fit` and design parameters
/// `params` (in table order), rendered with `fn = 48` facets. Returns NaN when a slice has the
/// wrong length; values outside the module's bounds are computed anyway (the module would assert).
pub fn volume_mm3(kind: HolderKind, fit: &[f64], params: &[f64]) -> f64 {
    volume_mm3_fn(kind, fit, params, DEFAULT_FN)
}

/// As [`volume_mm3`], for the module rendered with `fn` facets per circle.
pub fn volume_mm3_fn(kind: HolderKind, fit: &[f64], params: &[f64], fn_: u32) -> f64 {
    let n = fn_.max(3) as usize;
    match (kind, fit, params) {
        (HolderKind::SnapPipeClamp, &[pipe_d], &[wall_t, width, wrap_deg, interference]) => {
            snap_pipe(pipe_d, wall_t, width, wrap_deg, interference, n)
        }
        (HolderKind::CamPipeClamp, &[pipe_d], &[wall_t, width, cam_e]) => cam_pipe(pipe_d, wall_t, width, cam_e, n),
        (HolderKind::StrapPipeClamp, &[pipe_d], &[strap_w]) => strap_pipe(pipe_d, strap_w, n),
        (HolderKind::SnapBoxClamp, &[box_w, box_h], &[wall_t, width, lip_d, squeeze]) => {
            snap_box(box_w, box_h, wall_t, width, lip_d, squeeze)
        }
        (HolderKind::ToggleClamp, &[board_t], &[jaw_t, width, reach]) => toggle(board_t, jaw_t, width, reach, n),
        (HolderKind::SuctionCup, &[], &[cup_d, skirt_t, rim_w]) => suction(cup_d, skirt_t, rim_w, n),
        _ => f64::NAN,
    }
}

type Poly = Vec<[f64; 2]>;

/// One signed convex prism: polygon (counter-clockwise) times `[lo, hi]` along the axis.
#[derive(Clone, Debug)]
struct Piece {
    poly: Poly,
    lo: f64,
    hi: f64,
    sign: f64,
}

/// A solid as a signed sum of convex prisms.
#[derive(Clone, Debug, Default)]
struct Solid(Vec<Piece>);

impl Solid {
    /// The convex prism `poly × [-h/2, h/2]` (OpenSCAD's `linear_extrude(h, center = true)`).
    fn prism(poly: Poly, h: f64) -> Solid {
        Solid(vec![Piece { poly: ccw(poly), lo: -h / 2.0, hi: h / 2.0, sign: 1.0 }])
    }

    /// Several convex prisms of height `h`, unioned.
    fn union_of(polys: Vec<Poly>, h: f64) -> Solid {
        polys.into_iter().fold(Solid::default(), |acc, p| acc.union(&Solid::prism(p, h)))
    }

    fn intersect(&self, other: &Solid) -> Solid {
        let mut out = Vec::new();
        for a in &self.0 {
            for b in &other.0 {
                let lo = a.lo.max(b.lo);
                let hi = a.hi.min(b.hi);
                if hi <= lo {
                    continue;
                }
                if !boxes_overlap(&a.poly, &b.poly) {
                    continue;
                }
                let poly = clip(&a.poly, &b.poly);
                if poly.len() >= 3 && area(&poly) > 1e-12 {
                    out.push(Piece { poly, lo, hi, sign: a.sign * b.sign });
                }
            }
        }
        Solid(out)
    }

    fn scaled(mut self, s: f64) -> Solid {
        for p in &mut self.0 {
            p.sign *= s;
        }
        self
    }

    fn union(&self, other: &Solid) -> Solid {
        let mut out = self.0.clone();
        out.extend(other.0.iter().cloned());
        out.extend(self.intersect(other).scaled(-1.0).0);
        Solid(out)
    }

    fn minus(&self, other: &Solid) -> Solid {
        let mut out = self.0.clone();
        out.extend(self.intersect(other).scaled(-1.0).0);
        Solid(out)
    }

    fn volume(&self) -> f64 {
        self.0.iter().map(|p| p.sign * area(&p.poly) * (p.hi - p.lo)).sum()
    }
}

/// True when the bounding boxes of two polygons overlap (a cheap test before clipping).
fn boxes_overlap(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    let bb = |p: &[[f64; 2]]| {
        p.iter().fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |m, q| {
            [m[0].min(q[0]), m[1].min(q[1]), m[2].max(q[0]), m[3].max(q[1])]
        })
    };
    let (x, y) = (bb(a), bb(b));
    x[0] < y[2] && y[0] < x[2] && x[1] < y[3] && y[1] < x[3]
}

/// OpenSCAD's `circle(r, $fn = n)` centred at `c`: vertices at angles 360°·i/n.
fn ngon(c: [f64; 2], r: f64, n: usize) -> Poly {
    (0..n)
        .map(|i| {
            let phi = (360.0 * i as f64 / n as f64).to_radians();
            [c[0] + r * phi.cos(), c[1] + r * phi.sin()]
        })
        .collect()
}

/// `translate([x0, y0]) square([w, h])`.
fn rect(x0: f64, y0: f64, w: f64, h: f64) -> Poly {
    vec![[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]]
}

/// Shoelace signed area (positive counter-clockwise).
fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n).map(|i| {
        let a = p[i];
        let b = p[(i + 1) % n];
        a[0] * b[1] - b[0] * a[1]
    })
    .sum::<f64>()
        / 2.0
}

fn area(p: &[[f64; 2]]) -> f64 {
    signed_area(p).abs()
}

fn ccw(mut p: Poly) -> Poly {
    if signed_area(&p) < 0.0 {
        p.reverse();
    }
    p
}

/// Intersection of two convex counter-clockwise polygons (Sutherland–Hodgman).
fn clip(subject: &[[f64; 2]], clipper: &[[f64; 2]]) -> Poly {
    let mut out: Poly = subject.to_vec();
    let mut input: Poly = Vec::with_capacity(subject.len() + clipper.len());
    let m = clipper.len();
    for i in 0..m {
        if out.is_empty() {
            break;
        }
        let a = clipper[i];
        let b = clipper[(i + 1) % m];
        if (b[0] - a[0]).hypot(b[1] - a[1]) < 1e-9 {
            continue; // a (near-)duplicate vertex has no usable edge direction
        }
        let side = |p: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        std::mem::swap(&mut input, &mut out);
        out.clear();
        let k = input.len();
        for j in 0..k {
            let p = input[j];
            let q = input[(j + 1) % k];
            let sp = side(p);
            let sq = side(q);
            if sp >= 0.0 {
                out.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
    }
    // Drop near-duplicate consecutive vertices (a clip through a vertex makes them).
    let mut clean: Poly = Vec::with_capacity(out.len());
    for p in out {
        if clean.last().is_none_or(|q: &[f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) >= 1e-9) {
            clean.push(p);
        }
    }
    while clean.len() > 1 && (clean[0][0] - clean[clean.len() - 1][0]).hypot(clean[0][1] - clean[clean.len() - 1][1]) < 1e-9 {
        clean.pop();
    }
    clean
}

/// Convex hull (Andrew's monotone chain), counter-clockwise.
fn hull(mut pts: Vec<[f64; 2]>) -> Poly {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut lower: Poly = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Poly = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// OpenSCAD `rotate(deg)` of a 2-D point.
fn rot(p: [f64; 2], deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn snap_pipe(pipe_d: f64, wall_t: f64, width: f64, wrap_deg: f64, interference: f64, n: usize) -> f64 {
    let r_in = pipe_d / 2.0 - interference;
    let r_out = r_in + wall_t;
    let half = 180.0 - wrap_deg / 2.0;
    let big = 2.0 * r_out + 10.0;
    let lead = (wall_t / 2.0).min(1.5);
    let pad_w = r_out.min(12.0);
    let body = Solid::union_of(
        vec![
            ngon([0.0, 0.0], r_out, n),
            rect(r_in + wall_t / 2.0, -pad_w / 2.0, r_out + wall_t - (r_in + wall_t / 2.0), pad_w),
        ],
        width,
    );
    let t = half.to_radians().tan();
    let chamfer = [[r_in + lead, 0.0], [r_in - 0.5, -lead - 0.5], [r_in - 0.5, lead + 0.5]];
    let upper: Poly = chamfer.iter().map(|&p| rot(p, 180.0 - half)).collect();
    let lower: Poly = upper.iter().map(|p| [p[0], -p[1]]).collect();
    let cuts = Solid::union_of(
        vec![ngon([0.0, 0.0], r_in, n), vec![[0.0, 0.0], [-big, big * t], [-big, -big * t]], upper, lower],
        width + 2.0,
    );
    body.minus(&cuts).volume()
}

fn cam_pipe(pipe_d: f64, wall_t: f64, width: f64, cam_e: f64, n: usize) -> f64 {
    let r_in = pipe_d / 2.0 + 0.1;
    let r_out = r_in + wall_t;
    let gap = cam_e + 1.0;
    let ear_l = 16.0;
    let ear_x0 = -(r_out + ear_l);
    let ear_x1 = -(r_in + wall_t / 2.0);
    let ear_y = gap / 2.0 + wall_t;
    let bolt_x = -(r_out + ear_l / 2.0);
    let hole = 4.5;
    let pad_w = r_out.min(12.0);
    let big = 2.0 * r_out + ear_l + 10.0;
    let body = Solid::union_of(
        vec![
            ngon([0.0, 0.0], r_out, n),
            rect(ear_x0, -ear_y, ear_x1 - ear_x0, 2.0 * ear_y),
            rect(r_in + wall_t / 2.0, -pad_w / 2.0, r_out + wall_t - (r_in + wall_t / 2.0), pad_w),
        ],
        width,
    );
    let cuts = Solid::union_of(vec![ngon([0.0, 0.0], r_in, n), rect(-big, -gap / 2.0, big - r_in + 1.0, gap)], width + 2.0)
        .union(&Solid::prism(rect(bolt_x - hole / 2.0, -big, hole, 2.0 * big), hole));
    let ring = body.minus(&cuts).volume();

    let rc = 8.0;
    let piv = [bolt_x, ear_y + 0.5 + rc + cam_e];
    let lever_t = 5.0 + 2.0 * wall_t;
    let lobe = [piv[0], piv[1] - cam_e];
    let mut pts = ngon(lobe, rc, n);
    pts.extend(ngon([piv[0] - 40.0, piv[1]], 4.0, n));
    let lever = Solid::prism(hull(pts), lever_t);
    let lever_cuts = Solid::prism(ngon(piv, 4.1, n), lever_t + 2.0).union(&Solid::prism(ngon(lobe, rc + 1.0, n), 5.0));
    ring + lever.minus(&lever_cuts).volume()
}

fn strap_pipe(pipe_d: f64, strap_w: f64, n: usize) -> f64 {
    let wall = 3.0;
    let r_in = pipe_d / 2.0;
    let r_out = r_in + wall;
    let big = 2.0 * r_out + 20.0;
    let yb = 6.0 + 0.2 * r_in;
    let x_top = r_out + 6.0;
    let h = strap_w + 2.0 * wall;
    let t = 60f64.to_radians().tan();
    let wedge = Solid::prism(vec![[0.0, 0.0], [big, big * t], [big, -big * t]], h);
    let saddle = Solid::prism(ngon([0.0, 0.0], r_out, n), h).minus(&Solid::prism(ngon([0.0, 0.0], r_in, n), h)).intersect(&wedge);
    let block = Solid::prism(rect(r_in + wall / 2.0, -yb, x_top - (r_in + wall / 2.0), 2.0 * yb), h);
    let tunnel = Solid::prism(rect(r_out + 0.5, -big, 2.5, 2.0 * big), strap_w);
    saddle.union(&block).minus(&tunnel).volume()
}

fn snap_box(box_w: f64, box_h: f64, wall_t: f64, width: f64, lip_d: f64, squeeze: f64) -> f64 {
    let ix = box_w / 2.0 - squeeze;
    let iy = box_h / 2.0 + 0.15;
    let yb = -iy - lip_d;
    let yc = yb - lip_d / 30f64.to_radians().tan();
    let mut polys = vec![rect(-ix - wall_t, iy, 2.0 * (ix + wall_t), wall_t)];
    for s in [1.0, -1.0] {
        let arm = rect(ix, yc, wall_t, iy + wall_t - yc);
        let lip = [[ix, -iy], [ix - lip_d, yb], [ix, yc]];
        polys.push(arm.iter().map(|p| [s * p[0], p[1]]).collect());
        polys.push(lip.iter().map(|p| [s * p[0], p[1]]).collect());
    }
    Solid::union_of(polys, width).volume()
}

fn toggle(board_t: f64, jaw_t: f64, width: f64, reach: f64, n: usize) -> f64 {
    let c = 0.5;
    let rc = 5.0;
    let e = 1.2;
    let rp = 1.6;
    let rb = jaw_t / 2.0 + 1.5;
    let squeeze = 0.6;
    let v0 = board_t / 2.0 + rc + e - squeeze - jaw_t / 2.0;
    let vp = v0 + jaw_t / 2.0;
    let up = -reach;
    let vb = -board_t / 2.0 - jaw_t;
    let slot = width / 3.0;
    let frame = Solid::union_of(
        vec![
            rect(-reach, vb, reach + c + jaw_t, jaw_t),
            rect(c, vb, jaw_t, v0 + jaw_t - vb),
            rect(up, v0, c + jaw_t - up, jaw_t),
            ngon([up, vp], rb, n),
        ],
        width,
    );
    let pin = Solid::prism(ngon([up, vp], rp, n), width + 2.0);
    let frame_cuts = Solid::prism(rect(up - rb - 1.0, vp - rb - 1.0, 2.0 * rb + rc + 2.0, 2.0 * rb + 2.0), slot).union(&pin);
    let mut pts = ngon([up, vp - e], rc, n);
    pts.extend(ngon([up - 30.0, vp + 1.0], 3.0, n));
    let lever = Solid::prism(hull(pts), slot - 0.6);
    frame.minus(&frame_cuts).volume() + lever.minus(&pin).volume()
}

fn suction(cup_d: f64, skirt_t: f64, rim_w: f64, n: usize) -> f64 {
    let r = cup_d / 2.0;
    let hd = 0.18 * cup_d;
    let z_top = hd + skirt_t + 10.0;
    let profile = [
        [0.0, hd],
        [0.5 * r, 0.7 * hd],
        [r - rim_w, 0.0],
        [r, 0.0],
        [r, 0.6 * skirt_t],
        [r - rim_w, skirt_t],
        [0.5 * r, 0.7 * hd + skirt_t],
        [5.0, hd + skirt_t],
        [5.0, z_top],
        [0.0, z_top],
    ];
    // ∬ x dA over the profile = (1/6) Σ (x_i + x_{i+1}) (x_i y_{i+1} − x_{i+1} y_i).
    let k = profile.len();
    let moment: f64 = (0..k)
        .map(|i| {
            let a = profile[i];
            let b = profile[(i + 1) % k];
            (a[0] + b[0]) * (a[0] * b[1] - b[0] * a[1])
        })
        .sum::<f64>()
        / 6.0;
    let nf = n as f64;
    let c = nf / 2.0 * (2.0 * std::f64::consts::PI / nf).sin();
    2.0 * c * moment.abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_two_overlapping_squares_gives_their_overlap() {
        let a = rect(0.0, 0.0, 2.0, 2.0);
        let b = rect(1.0, 1.0, 2.0, 2.0);
        assert!((area(&clip(&a, &b)) - 1.0).abs() < 1e-12);
        let ab = Solid::union_of(vec![a, b], 1.0);
        assert!((ab.volume() - 7.0).abs() < 1e-12);
    }

    #[test]
    fn a_faceted_annulus_has_the_polygon_area_difference() {
        let ring = Solid::prism(ngon([0.0, 0.0], 10.0, 8), 2.0).minus(&Solid::prism(ngon([0.0, 0.0], 5.0, 8), 4.0));
        let c = 4.0 * (std::f64::consts::PI / 4.0).sin();
        assert!((ring.volume() - 2.0 * c * (100.0 - 25.0)).abs() < 1e-9);
    }

    #[test]
    fn a_wrong_number_of_arguments_gives_nan() {
        assert!(volume_mm3(HolderKind::SnapPipeClamp, &[25.0], &[3.0]).is_nan());
    }
}
