//! The gallery page (`index.html`) a user looks at to choose a design.
//!
//! Self-contained and offline: inline CSS, a few lines of inline JavaScript (it only marks images
//! that failed to load), no fonts, scripts or requests from elsewhere; a Content-Security-Policy
//! forbids any network access. Candidate pictures are referenced by **relative path** (the PNGs
//! sit beside the page), so the page stays small; every link is checked to exist before the page
//! is written. Each card shows the numbers with units and the exact shell commands to open the
//! assembly in OpenSCAD, re-render it with our engine and slice it with PrusaSlicer.

use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

use super::PreviewError;

/// One candidate design as the gallery shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateCard {
    /// Short id (`c1`, `c2`, ...), also the HTML anchor.
    pub id: String,
    /// The candidate's picture, relative to the page's folder.
    pub image: String,
    /// One line per holder (e.g. `A: cylinder clamp, D22 mm`).
    pub holders: Vec<String>,
    /// Printed (plastic) volume, mm^3.
    pub printed_volume_mm3: f64,
    /// Printed mass, g.
    pub mass_g: f64,
    /// Grip margin: holding force / required force (>= 1 holds), for mechanical holders.
    pub grip_margin: Option<f64>,
    /// Holdability score of a free-form shell (0..1), when there is one.
    pub holdability: Option<f64>,
    /// Rod radius, mm.
    pub rod_radius_mm: f64,
    /// Directions (unit vectors, world frame) an object can still slide out along; empty = held.
    pub free_directions: Vec<[f64; 3]>,
    /// The assembly `.scad`, relative to the page's folder.
    pub assembly: String,
    /// `(label, shell command)` pairs, run from the page's folder (see [`standard_commands`]).
    pub commands: Vec<(String, String)>,
    /// The rendered mesh (STL/3MF), relative to the page's folder, when one was written.
    pub mesh: Option<String>,
    /// True when the final mesh passed every check against both objects.
    pub valid: bool,
    /// What failed, one line per check (empty when valid).
    pub problems: Vec<String>,
    /// Print-ready output (parts laid flat, bill of materials, PrusaSlicer's estimate), when made.
    pub print: Option<crate::print::PrintReady>,
}

/// The whole gallery page.
#[derive(Clone, Debug, PartialEq)]
pub struct GalleryPage {
    /// Page heading.
    pub title: String,
    /// The job's name.
    pub job_name: String,
    /// The random seed the candidates were made with.
    pub seed: u64,
    /// The candidates, best first.
    pub candidates: Vec<CandidateCard>,
}

/// Quotes `s` for a POSIX shell when needed (`'...'`, with `'` written as `'\''`).
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The usual commands for one candidate, paths relative to the gallery folder: open `assembly`
/// in OpenSCAD, re-render it with `autoconnect render` into `mesh_out`, and slice `mesh_out`
/// with PrusaSlicer into a `.gcode` beside it.
pub fn standard_commands(assembly: &str, mesh_out: &str) -> Vec<(String, String)> {
    let gcode = match mesh_out.rsplit_once('.') {
        Some((stem, _)) if !stem.is_empty() && !stem.ends_with('/') => format!("{stem}.gcode"),
        _ => format!("{mesh_out}.gcode"),
    };
    vec![
        ("Open in OpenSCAD".to_string(), format!("openscad {}", shell_quote(assembly))),
        (
            "Re-render with autoconnect".to_string(),
            format!("autoconnect render {} --out {} --force", shell_quote(assembly), shell_quote(mesh_out)),
        ),
        (
            "Slice with PrusaSlicer".to_string(),
            format!("prusa-slicer --export-gcode --output {} {}", shell_quote(&gcode), shell_quote(mesh_out)),
        ),
    ]
}

/// Escapes text for HTML element content and attribute values (the one HTML escape,
/// [`crate::escape::html`]).
pub fn escape(s: &str) -> String {
    crate::escape::html(s)
}

/// Percent-encodes a relative path for `href`/`src` (keeps `/` and unreserved characters).
fn url_path(s: &str) -> String {
    let mut o = String::new();
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            o.push(b as char);
        } else {
            let _ = write!(o, "%{b:02X}");
        }
    }
    o
}

/// A number with `digits` decimals and thin thousands groups, or `n/a` when not finite.
fn num(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "n/a".to_string();
    }
    let s = format!("{:.*}", digits, x.abs());
    let (int, frac) = match s.split_once('.') {
        Some((i, f)) => (i.to_string(), format!(".{f}")),
        None => (s.clone(), String::new()),
    };
    let mut grouped = String::new();
    for (k, ch) in int.chars().enumerate() {
        if k > 0 && (int.len() - k) % 3 == 0 {
            grouped.push('\u{2009}');
        }
        grouped.push(ch);
    }
    let sign = if x < 0.0 && s.chars().any(|c| c.is_ascii_digit() && c != '0') { "-" } else { "" };
    format!("{sign}{grouped}{frac}")
}

fn direction(d: &[f64; 3]) -> String {
    let f = |v: f64| if v.is_finite() { format!("{v:+.2}") } else { "n/a".into() };
    format!("({}, {}, {})", f(d[0]), f(d[1]), f(d[2]))
}

const CSS: &str = "\
*{box-sizing:border-box}
body{margin:0;padding:1.2rem 1.6rem;font:15px/1.45 system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;color:#23262d;background:#f3f5f8}
h1{margin:0 0 .2rem;font-size:1.6rem}
.meta{color:#5a6270;margin:0 0 1rem}
table.summary{border-collapse:collapse;margin:0 0 1.4rem;background:#fff}
table.summary th,table.summary td{padding:.3rem .7rem;border:1px solid #d9dee6;text-align:right}
table.summary th:first-child,table.summary td:first-child{text-align:left}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:1.2rem}
.card{background:#fff;border:1px solid #d9dee6;border-radius:8px;padding:1rem;box-shadow:0 1px 3px rgba(0,0,0,.06)}
.card h2{margin:0 0 .6rem;font-size:1.25rem}
.card img{display:block;width:100%;height:auto;border:1px solid #e3e7ee;border-radius:4px;background:#eef1f6}
.missing{padding:2rem;text-align:center;background:#fdecea;color:#8a1c1c;border-radius:4px}
dl{display:grid;grid-template-columns:max-content 1fr;gap:.2rem .9rem;margin:.8rem 0}
dt{color:#5a6270}dd{margin:0}
ul{margin:0;padding-left:1.1rem}
pre{margin:.2rem 0 .6rem;padding:.5rem .6rem;background:#1f2330;color:#e8ecf3;border-radius:4px;overflow-x:auto;user-select:all;font:13px/1.4 ui-monospace,'DejaVu Sans Mono',monospace}
.cmd{margin:0;color:#5a6270;font-size:.9rem}
.warn{margin:.3rem 0;padding:.3rem .5rem;background:#fff4e5;color:#8a4b00;border-radius:4px}
.card h3{margin:.8rem 0 .3rem;font-size:1.05rem}
.card.invalid{border:2px solid #c0392b;background:#fff7f6}
.verdict{margin:0 0 .6rem;padding:.45rem .6rem;border-radius:4px;font-weight:600}
.verdict.ok{background:#e6f4ea;color:#1e6b34}
.verdict.bad{background:#fdecea;color:#8a1c1c}
.verdict ul{font-weight:400;margin-top:.25rem}
td.bad{color:#8a1c1c;font-weight:600}
a{color:#1d5fbf}
";

/// The page as HTML text (no files are checked; see [`write_index_html`]).
pub fn index_html(page: &GalleryPage, folder: Option<&Path>) -> String {
    let mut h = String::new();
    let e = escape;
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' data: file:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n\
         <title>{}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n",
        e(&page.title)
    );
    let _ = writeln!(h, "<h1>{}</h1>", e(&page.title));
    let _ = writeln!(
        h,
        "<p class=\"meta\">Job <b>{}</b> &middot; seed {} &middot; {} candidate{}. Units: mm, g. \
         Run the commands from the folder that holds this page{}.</p>",
        e(&page.job_name),
        page.seed,
        page.candidates.len(),
        if page.candidates.len() == 1 { "" } else { "s" },
        match folder {
            Some(f) => format!(" (<code>cd {}</code>)", e(&shell_quote(&f.display().to_string()))),
            // Where the page is now, filled in when it is opened (the folder may have moved).
            None => " (<code id=\"here\"></code>)".to_string(),
        }
    );
    if !page.candidates.is_empty() {
        h.push_str("<table class=\"summary\">\n<tr><th>Candidate</th><th>Checks</th><th>Printed volume (mm³)</th><th>Mass (g)</th><th>Grip margin</th><th>Holdability</th><th>Rod radius (mm)</th><th>Parts</th><th>Print time</th><th>Filament (g)</th></tr>\n");
        for c in &page.candidates {
            let est = c.print.as_ref().and_then(|p| p.estimate.as_ref()).filter(|e| e.failures.is_empty());
            let _ = writeln!(
                h,
                "<tr><td><a href=\"#cand-{id}\">{id}</a></td>{}<td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                if c.valid { "<td>valid</td>".to_string() } else { format!("<td class=\"bad\">INVALID ({})</td>", c.problems.len()) },
                num(c.printed_volume_mm3, 0),
                num(c.mass_g, 1),
                c.grip_margin.map(|g| format!("{}×", num(g, 2))).unwrap_or_else(|| "–".into()),
                c.holdability.map(|g| num(g, 2)).unwrap_or_else(|| "–".into()),
                num(c.rod_radius_mm, 2),
                c.print.as_ref().map(|p| p.parts.len().to_string()).unwrap_or_else(|| "–".into()),
                est.map(|x| escape(&crate::print::estimate::duration_text(x.total_time_s))).unwrap_or_else(|| "–".into()),
                est.map(|x| num(x.filament_g_by_material.values().sum(), 1)).unwrap_or_else(|| "–".into()),
                id = e(&c.id)
            );
        }
        h.push_str("</table>\n");
    } else {
        h.push_str("<p>No candidate was found for this job.</p>\n");
    }
    h.push_str("<div class=\"grid\">\n");
    for c in &page.candidates {
        card(&mut h, c);
    }
    h.push_str("</div>\n");
    // Marks the page once loaded: how many pictures decoded, so a missing one is obvious (the
    // broken image itself is replaced by a notice by its `onerror` handler).
    h.push_str(
        "<script>(function(){var c=document.getElementById('here');if(!c)return;var p=decodeURIComponent(location.pathname);\
         p=p.substring(0,p.lastIndexOf('/'))||'/';c.textContent='cd \\''+p.replace(/'/g,\"'\\\\''\")+'\\'';})();</script>\n\
         <script>window.addEventListener('load',function(){var n=0;for(var i of document.images){if(i.complete&&i.naturalWidth>0)n++;}document.body.setAttribute('data-images-loaded',n);});</script>\n</body>\n</html>\n",
    );
    h
}

fn card(h: &mut String, c: &CandidateCard) {
    let e = escape;
    let class = if c.valid { "card" } else { "card invalid" };
    let _ = writeln!(h, "<article class=\"{class}\" id=\"cand-{}\">\n<h2>Candidate {}</h2>", e(&c.id), e(&c.id));
    if c.valid {
        h.push_str("<p class=\"verdict ok\">Valid: the final mesh passed every check against both objects.</p>\n");
    } else {
        h.push_str("<div class=\"verdict bad\">INVALID: do not print this design as it is.<ul>");
        for p in &c.problems {
            let _ = write!(h, "<li>{}</li>", e(p));
        }
        h.push_str("</ul></div>\n");
    }
    let _ = writeln!(
        h,
        "<a href=\"{src}\"><img src=\"{src}\" alt=\"Candidate {id}: front, side, top and isometric views\" \
         onerror=\"var p=document.createElement('p');p.className='missing';p.textContent='Picture missing: '+this.getAttribute('src');this.parentNode.replaceWith(p);\"></a>",
        src = e(&url_path(&c.image)),
        id = e(&c.id)
    );
    h.push_str("<dl>\n<dt>Holders</dt><dd>");
    if c.holders.is_empty() {
        h.push('–');
    } else {
        h.push_str("<ul>");
        for x in &c.holders {
            let _ = write!(h, "<li>{}</li>", e(x));
        }
        h.push_str("</ul>");
    }
    h.push_str("</dd>\n");
    let _ = writeln!(
        h,
        "<dt>Printed volume</dt><dd>{} mm³ ({} cm³)</dd>",
        num(c.printed_volume_mm3, 0),
        num(c.printed_volume_mm3 / 1000.0, 2)
    );
    let _ = writeln!(h, "<dt>Mass</dt><dd>{} g</dd>", num(c.mass_g, 1));
    if let Some(g) = c.grip_margin {
        let _ = writeln!(h, "<dt>Grip margin</dt><dd>{}× the required holding force</dd>", num(g, 2));
    }
    if let Some(s) = c.holdability {
        let _ = writeln!(h, "<dt>Holdability</dt><dd>{} (0 = falls out, 1 = fully enclosed)</dd>", num(s, 2));
    }
    let _ = writeln!(h, "<dt>Rod radius</dt><dd>{} mm</dd>", num(c.rod_radius_mm, 2));
    h.push_str("<dt>Free directions</dt><dd>");
    if c.free_directions.is_empty() {
        h.push_str("none: held in every direction");
    } else {
        let list: Vec<String> = c.free_directions.iter().map(direction).collect();
        let _ = write!(h, "{} (unit vectors, world frame)", e(&list.join(", ")));
    }
    h.push_str("</dd>\n");
    let _ = write!(h, "<dt>Files</dt><dd><a href=\"{}\">{}</a>", e(&url_path(&c.assembly)), e(&c.assembly));
    if let Some(m) = &c.mesh {
        let _ = write!(h, " &middot; <a href=\"{}\">{}</a>", e(&url_path(m)), e(m));
    }
    h.push_str("</dd>\n</dl>\n");
    if let Some(p) = &c.print {
        print_section(h, p, c.valid);
    }
    for (label, cmd) in &c.commands {
        let _ = writeln!(h, "<p class=\"cmd\">{}</p><pre><code>{}</code></pre>", e(label), e(cmd));
    }
    h.push_str("</article>\n");
}

/// The print-ready part of a card: parts laid flat (material, mass, support before and after),
/// the bill of materials, PrusaSlicer's estimate (valid candidates only) and the print warnings.
fn print_section(h: &mut String, p: &crate::print::PrintReady, valid: bool) {
    let e = escape;
    h.push_str("<h3>Print</h3>\n<table class=\"summary parts\">\n<tr><th>Part</th><th>Material</th><th>Mass (g)</th><th>Support as designed (mm²)</th><th>Support laid flat (mm²)</th><th>Bed contact (mm²)</th></tr>\n");
    for part in &p.parts {
        let _ = writeln!(
            h,
            "<tr><td><a href=\"{}\">{}</a></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            e(&url_path(&part.file)),
            e(&part.name),
            e(&part.material),
            num(part.mass_g, 1),
            num(part.support_before.overhang_mm2, 0),
            num(part.support_after.overhang_mm2, 0),
            num(part.support_after.bed_contact_mm2, 0)
        );
    }
    h.push_str("</table>\n");
    let _ = writeln!(
        h,
        "<p class=\"cmd\">All parts on one plate: <a href=\"{}\">{}</a> (named objects, laid flat; support = facets facing down more than 45° from vertical, off the bed, an estimate).</p>",
        e(&url_path(&p.print_3mf)),
        e(&p.print_3mf)
    );
    h.push_str("<p class=\"cmd\">Bill of materials</p>\n<ul class=\"bom\">");
    for b in &p.bom {
        let size = if b.size.is_empty() { String::new() } else { format!(", {}", b.size) };
        let _ = write!(h, "<li>{} × {}{} <span class=\"cmd\">({}; {})</span></li>", b.qty, e(&b.item), e(&size), e(&b.used_for), e(&b.note));
    }
    h.push_str("</ul>\n");
    match &p.estimate {
        Some(est) => {
            let grams: Vec<String> = est.filament_g_by_material.iter().map(|(m, g)| format!("{} g {}", num(*g, 1), e(m))).collect();
            let _ = writeln!(
                h,
                "<p class=\"estimate\">PrusaSlicer: {} printing, filament {} ({} part{}{}).</p>",
                e(&crate::print::estimate::duration_text(est.total_time_s)),
                grams.join(" + "),
                est.parts.len(),
                if est.parts.len() == 1 { "" } else { "s" },
                if est.parts.iter().any(|x| x.supports) { ", with supports where needed" } else { "" }
            );
            for f in &est.failures {
                let _ = writeln!(h, "<p class=\"warn\">Not sliced: {}</p>", e(f));
            }
        }
        None if valid => h.push_str("<p class=\"cmd\">No print estimate (PrusaSlicer not run).</p>\n"),
        None => h.push_str("<p class=\"cmd\">Not sliced: this candidate failed a check.</p>\n"),
    }
    for w in &p.warnings {
        let _ = writeln!(h, "<p class=\"warn\">{}</p>", e(w));
    }
}

/// Checks that `link` is a relative path to an existing file under `dir`.
fn check_link(dir: &Path, card: &str, what: &str, link: &str) -> Result<(), PreviewError> {
    let bad = |why: &str| PreviewError::BadLink { card: card.into(), what: what.into(), path: link.into(), why: why.into() };
    let p = Path::new(link);
    if link.is_empty() {
        return Err(bad("is empty"));
    }
    if link.contains("://") || p.components().any(|c| matches!(c, Component::RootDir | Component::Prefix(_))) {
        return Err(bad("is not a relative path"));
    }
    if !dir.join(p).is_file() {
        return Err(bad(&format!("does not exist in {}", dir.display())));
    }
    Ok(())
}

/// Writes `dir/index.html` for `page` (atomically; an existing page is replaced only with
/// `force`) after checking that every card's image, assembly and mesh exists under `dir`.
/// Returns the page's path.
pub fn write_index_html(dir: &Path, page: &GalleryPage, force: bool) -> Result<PathBuf, PreviewError> {
    for c in &page.candidates {
        check_link(dir, &c.id, "image", &c.image)?;
        check_link(dir, &c.id, "assembly", &c.assembly)?;
        if let Some(m) = &c.mesh {
            check_link(dir, &c.id, "mesh", m)?;
        }
        if let Some(p) = &c.print {
            check_link(dir, &c.id, "print 3MF", &p.print_3mf)?;
            for part in &p.parts {
                check_link(dir, &c.id, "part", &part.file)?;
            }
        }
    }
    // No absolute folder in the page: it is often written to a staging folder and moved.
    let path = dir.join("index.html");
    crate::fsout::write_text(&path, &index_html(page, None), force)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_links_are_percent_encoded() {
        assert_eq!(escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
        assert_eq!(url_path("c 1/pic#1.png"), "c%201/pic%231.png");
        assert_eq!(shell_quote("c1/assembly.scad"), "c1/assembly.scad");
        assert_eq!(shell_quote("my file's.stl"), "'my file'\\''s.stl'");
    }

    #[test]
    fn numbers_are_grouped_and_non_finite_shows_na() {
        assert_eq!(num(12345.6, 0), "12\u{2009}346");
        assert_eq!(num(-0.004, 2), "0.00");
        assert_eq!(num(-1234.5, 1), "-1\u{2009}234.5");
        assert_eq!(num(f64::NAN, 1), "n/a");
    }

    #[test]
    fn standard_commands_slice_the_mesh_they_render() {
        let c = standard_commands("c1/assembly.scad", "c1/connector.stl");
        assert_eq!(c[0].1, "openscad c1/assembly.scad");
        assert!(c[1].1.starts_with("autoconnect render c1/assembly.scad --out c1/connector.stl"));
        assert_eq!(c[2].1, "prusa-slicer --export-gcode --output c1/connector.gcode c1/connector.stl");
    }

    #[test]
    fn a_missing_picture_is_refused_before_writing() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("a.scad"), "cube(1);").unwrap();
        let page = GalleryPage {
            title: "t".into(),
            job_name: "j".into(),
            seed: 1,
            candidates: vec![CandidateCard {
                id: "c1".into(),
                image: "c1.png".into(),
                holders: vec![],
                valid: true,
                problems: vec![],
                printed_volume_mm3: 1.0,
                mass_g: 1.0,
                grip_margin: None,
                holdability: None,
                rod_radius_mm: 1.0,
                free_directions: vec![],
                assembly: "a.scad".into(),
                commands: vec![],
                mesh: None,
                print: None,
            }],
        };
        let err = write_index_html(d.path(), &page, false).unwrap_err();
        assert!(err.to_string().contains("c1.png"), "{err}");
        assert!(!d.path().join("index.html").exists());
        let mut abs = page.clone();
        abs.candidates[0].image = "/etc/passwd".into();
        assert!(write_index_html(d.path(), &abs, false).unwrap_err().to_string().contains("not a relative path"));
    }
}
