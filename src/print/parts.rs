//! A candidate's connector split into the parts a maker prints: one per connected body, each
//! named from the holder library's data (`[[holder.body]]`), and a body fused from regions that
//! need different materials (the TPU suction cup on a PLA rod) split into one part per material.

use super::{HolderPlacement, PrintError};
use crate::holders::table;
use crate::manifold::Solid;
use crate::mesh::{clean, Mesh};
use nalgebra::Point3;
use std::path::Path;

/// One printed part before it is laid on the bed (world mm).
#[derive(Clone, Debug)]
pub struct NamedPart {
    /// File stem and 3MF object name (e.g. `connector`, `toggle_clamp_lever`).
    pub name: String,
    /// What it is, for the page and the bill of materials.
    pub doc: String,
    /// Material name (`PLA`, `TPU 95A`, ...).
    pub material: String,
    /// The part's closed mesh, world frame, mm.
    pub mesh: Mesh,
}

/// Connected bodies of `mesh` (triangles sharing a vertex position), each as its own mesh.
pub fn bodies(mesh: &Mesh) -> Vec<Mesh> {
    let m = clean::for_writing(mesh);
    // Breadth-first over the vertex -> triangles incidence.
    let mut by_vertex: Vec<Vec<u32>> = vec![Vec::new(); m.vertices.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        for &v in tri {
            by_vertex[v as usize].push(t as u32);
        }
    }
    let mut label = vec![usize::MAX; m.triangles.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for start in 0..m.triangles.len() {
        if label[start] != usize::MAX {
            continue;
        }
        let g = groups.len();
        let mut stack = vec![start];
        label[start] = g;
        let mut members = Vec::new();
        while let Some(t) = stack.pop() {
            members.push(t);
            for &v in &m.triangles[t] {
                for &n in &by_vertex[v as usize] {
                    if label[n as usize] == usize::MAX {
                        label[n as usize] = g;
                        stack.push(n as usize);
                    }
                }
            }
        }
        members.sort_unstable();
        groups.push(members);
    }
    groups.iter().map(|g| m.submesh(g)).collect()
}

/// Distance (mm) from `p` to the surface of `m`.
fn distance_to(m: &Mesh, p: &Point3<f64>) -> f64 {
    crate::mesh::bvh::TriangleBvh::new(m).nearest(p, f64::INFINITY).map(|n| n.distance).unwrap_or(f64::INFINITY)
}

/// The holder module `h` rendered alone in world coordinates (its pose applied), split into
/// bodies: the one carrying the rod anchor first, then the others largest first.
fn holder_bodies(lib: &Path, h: &HolderPlacement, fragments: u32) -> Result<Vec<Mesh>, PrintError> {
    let name = h.kind.name();
    let args: Vec<String> = h.arguments.iter().map(|(n, v)| format!("{n} = {}", crate::assembly::num(*v))).collect();
    let fn_arg = if crate::assembly::module_takes_fragments(name) { format!(", fn = {fragments}") } else { String::new() };
    let file = lib.join("holders").join(format!("{name}.scad"));
    let src = format!("use <{}>\n{name}({}{fn_arg});\n", file.display(), args.join(", "));
    let failed = |detail: String| PrintError::Holder { kind: name.to_string(), detail };
    let scad = |source| PrintError::HolderScad { kind: name.to_string(), source };
    let ev = crate::render::lang::evaluate_source(&src, &lib.join("_print_probe.scad"), &[]).map_err(scad)?;
    let local = crate::render::geometry::build(&ev.csg).map_err(|source| PrintError::HolderGeometry { kind: name.to_string(), source })?;
    let anchor = crate::render::lang::eval_expression(&file, &format!("{name}_anchor({})", args.join(", "))).map_err(scad)?;
    let at = match &anchor {
        crate::render::lang::Value::Vector(items) if !items.is_empty() => items[0].as_vec3(),
        _ => None,
    }
    .ok_or_else(|| failed(format!("{name}_anchor() returned {} instead of [pos, dir]", anchor.to_echo_string())))?;
    let at = Point3::from(at);
    let mut parts = bodies(&local);
    let gap = |m: &Mesh| distance_to(m, &at);
    let main = (0..parts.len()).min_by(|&a, &b| gap(&parts[a]).total_cmp(&gap(&parts[b]))).ok_or_else(|| failed("the module drew nothing".into()))?;
    let first = parts.remove(main);
    parts.sort_by(|a, b| b.volume().total_cmp(&a.volume()));
    parts.insert(0, first);
    Ok(parts.into_iter().map(|m| m.transformed(&h.pose)).collect())
}

/// How much further than the other-material region the connector is cut back (mm): the region's
/// surfaces coincide with the connector's, and cutting exactly along them leaves slivers.
pub const REGION_GAP_MM: f64 = 0.02;

/// `mesh` grown by about `d` (mm): the union of six copies moved by `d` along +-x, +-y, +-z, so
/// every point of its surface lies strictly inside.
fn dilated(mesh: &Mesh, d: f64) -> crate::manifold::Result<Solid> {
    let base = Solid::from_mesh(mesh)?;
    let mut copies = vec![base.clone()];
    for k in 0..3 {
        for s in [d, -d] {
            let mut v = [0.0; 3];
            v[k] = s;
            copies.push(base.translate(v)?);
        }
    }
    Solid::union_all(&copies)
}

/// Two bodies are the same when their volumes agree within 0.5 % and their volume centroids
/// within 0.05 mm (bodies are rendered by the same engine from the same module).
fn same_body(a: &Mesh, b: &Mesh) -> bool {
    let (va, vb) = (a.volume(), b.volume());
    (va - vb).abs() <= 0.005 * va.abs().max(vb.abs()) && (a.volume_centroid() - b.volume_centroid()).norm() <= 0.05
}

/// The parts of a candidate: the body the rod joins (`connector`, in the job's `material`), each
/// holder's separately printed bodies (`<kind>_<body>`, from `data/holders.toml`), `loose` parts
/// printed on their own (split shell parts), and, when a holder needs another material (the
/// suction cup in TPU), its region cut out of the connector as a part of its own. Bodies that
/// match nothing are kept as `piece_N` with a warning. `rod_mid` (the rod's middle) picks the
/// body the rod joins.
#[allow(clippy::too_many_arguments)]
pub fn named_parts(
    lib: &Path,
    connector: &Mesh,
    holders: &[HolderPlacement],
    loose: &[(String, String, Mesh)],
    rod_mid: Option<Point3<f64>>,
    material: &str,
    fragments: u32,
    warnings: &mut Vec<String>,
) -> Result<Vec<NamedPart>, PrintError> {
    let mut pieces = bodies(connector);
    let mut out: Vec<NamedPart> = Vec::new();
    let mut used_names: Vec<String> = Vec::new();
    let mut unique = |base: String, object: &str| -> String {
        let name = if used_names.contains(&base) { format!("{object}_{base}") } else { base };
        used_names.push(name.clone());
        name
    };
    // Separately printed holder bodies, matched to the connector's pieces.
    let mut regions: Vec<(HolderPlacement, Mesh, String)> = Vec::new();
    for h in holders {
        let data = table::print_data(h.kind);
        let rendered = holder_bodies(lib, h, fragments)?;
        if rendered.len() != 1 + data.bodies.len() {
            warnings.push(format!(
                "{} on '{}' drew {} separate bodies, data/holders.toml lists {}; the extra ones are named piece_N",
                h.kind.name(),
                h.object,
                rendered.len(),
                1 + data.bodies.len()
            ));
        }
        for (body, spec) in rendered.iter().skip(1).zip(&data.bodies) {
            match pieces.iter().position(|p| same_body(p, body)) {
                Some(k) => {
                    let mesh = pieces.remove(k);
                    let name = unique(format!("{}_{}", h.kind.name(), spec.name), &h.object);
                    let mat = spec.material.clone().or_else(|| data.material.clone()).unwrap_or_else(|| material.to_string());
                    out.push(NamedPart { name, doc: format!("{} on '{}': {}", h.kind.name(), h.object, spec.doc), material: mat, mesh });
                }
                None => warnings.push(format!(
                    "the {} of the {} on '{}' touches the rest of the connector and would print fused to it",
                    spec.name,
                    h.kind.name(),
                    h.object
                )),
            }
        }
        if let (Some(mat), Some(main)) = (&data.material, rendered.first()) {
            if mat != material {
                regions.push((h.clone(), main.clone(), mat.clone()));
            }
        }
    }
    // The body the rod joins: the piece nearest the rod's middle (else the largest).
    let near_rod = |m: &Mesh| match rod_mid {
        Some(c) => distance_to(m, &c),
        None => -m.volume(),
    };
    let main_index = (0..pieces.len()).min_by(|&a, &b| near_rod(&pieces[a]).total_cmp(&near_rod(&pieces[b])));
    if let Some(k) = main_index {
        let main = pieces.remove(k);
        let mut rest = main.clone();
        // Regions of other materials: cut out, each a part of its own.
        for (h, region, mat) in &regions {
            let cut = Solid::from_mesh(&rest)
                .and_then(|a| dilated(region, REGION_GAP_MM).and_then(|b| a.difference(&b)))
                .map_err(|source| PrintError::RegionCut { kind: h.kind.name().to_string(), material: mat.to_string(), source })?;
            // The cut leaves the connector whole; anything else is a sliver of the boolean.
            let mut kept = bodies(&cut.to_mesh());
            kept.sort_by(|a, b| b.volume().total_cmp(&a.volume()));
            rest = kept.into_iter().next().ok_or_else(|| PrintError::Holder {
                kind: h.kind.name().to_string(),
                detail: format!("cutting the {mat} region out left nothing"),
            })?;
            let name = unique(h.kind.name().to_string(), &h.object);
            out.push(NamedPart {
                name,
                doc: format!("the {} on '{}', printed in {mat}; it meets the {material} connector at the rod's end", h.kind.name(), h.object),
                material: mat.clone(),
                mesh: region.clone(),
            });
            warnings.push(format!(
                "the {} on '{}' needs {mat} and the rest {material}: printed as two parts that meet at the rod's end (glue them, or print connector.3mf on a multi-material printer with each region in its material)",
                h.kind.name(),
                h.object
            ));
        }
        let name = unique("connector".to_string(), "connector");
        out.insert(0, NamedPart { name, doc: "the body the rod joins: holders' frames, rod and any shell or printed object".into(), material: material.to_string(), mesh: rest });
    }
    for (i, p) in pieces.into_iter().enumerate() {
        let name = unique(format!("piece_{}", i + 1), "piece");
        warnings.push(format!("{name}: a separate body no holder's data names ({:.0} mm^3); check that it belongs", p.volume()));
        out.push(NamedPart { name, doc: "a separate body".into(), material: material.to_string(), mesh: p });
    }
    for (name, doc, mesh) in loose {
        let name = unique(name.clone(), "loose");
        out.push(NamedPart { name, doc: doc.clone(), material: material.to_string(), mesh: mesh.clone() });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_separate_cubes_are_two_bodies() {
        let a = Solid::cube([1.0; 3], false).unwrap();
        let b = Solid::cube([1.0; 3], false).unwrap().translate([3.0, 0.0, 0.0]).unwrap();
        let m = a.union(&b).unwrap().to_mesh();
        let parts = bodies(&m);
        assert_eq!(parts.len(), 2);
        assert!(parts.iter().all(|p| (p.volume() - 1.0).abs() < 1e-9));
    }
}
