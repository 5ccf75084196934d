use autoconnect::mesh::{bvh::TriangleBvh, Mesh};
use nalgebra::Point3;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let txt = std::fs::read_to_string(&args[1]).unwrap();
    let p0 = txt.find("points = [").unwrap() + 10;
    let p1 = txt.find("], faces").unwrap();
    let f1 = txt.find("], convexity").unwrap();
    let nums = |s: &str| -> Vec<f64> { s.split(|c: char| c == '[' || c == ']' || c == ',' || c.is_whitespace()).filter(|x| !x.is_empty()).map(|x| x.parse().unwrap()).collect() };
    let p = nums(&txt[p0..p1]);
    let f = nums(&txt[p1 + 18..f1]);
    let shell = Mesh { vertices: p.chunks(3).map(|c| Point3::new(c[0], c[1], c[2])).collect(), triangles: f.chunks(3).map(|c| [c[0] as u32, c[2] as u32, c[1] as u32]).collect() };
    let target = autoconnect::mesh::io::load(std::path::Path::new(&args[2])).unwrap();
    let tree = TriangleBvh::new(&target);
    // classes by distance of barycentre to target: inner (<0.6), rim (0.6..2.9), outer (>=2.9)
    let mut stats = [[0usize; 2]; 3];
    let mut area = [[0f64; 2]; 3];
    for t in 0..shell.triangles.len() {
        let [a, b, c] = shell.corners(t);
        let ar = 0.5 * (b - a).cross(&(c - a)).norm();
        let d = tree.nearest(&shell.barycentre(t), f64::INFINITY).map(|n| n.distance).unwrap_or(99.0);
        let k = if d < 0.6 { 0 } else if d < 2.9 { 1 } else { 2 };
        let s = if ar < 0.3 { 0 } else { 1 };
        stats[k][s] += 1;
        area[k][s] += ar;
    }
    for (k, name) in ["inner", "rim/between", "outer"].iter().enumerate() {
        println!("{name}: small {} tris ({:.0} mm2), big {} tris ({:.0} mm2)", stats[k][0], area[k][0], stats[k][1], area[k][1]);
    }
}
