//! Integration tests: the placement preview (`autoconnect preview`), the pictures, contact
//! sheet and `index.html` written by `connect` (checked in headless Chromium over the DevTools
//! protocol: no console errors, no failed or network requests, the pictures on screen), and
//! `pick` (the print-ready mesh equals the assembly's render; PrusaSlicer's estimate).

use crate::common;
use autoconnect::mesh::{check, io};
use autoconnect::pictures::{SHELL_COLOR, BASE_HOLDER_COLOR, COM_COLOR, FREE_COLOR, GRAVITY_COLOR, HOLDER_COLOR, ROD_COLOR, SHEET_COLUMNS, TILE_PX, VIEWS};
use autoconnect::pipeline::{self, ConnectOptions};
use autoconnect::preview::sheet::CAPTION_H;
use autoconnect::preview::{Image, Rgb};
use autoconnect::render::{self, Engine};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A small job of our own: a 0.3 kg can (66 mm) held beside a 40 mm table leg, both
/// cylinders, so the connector is two mechanical holders and a rod. `{Y}` is the can's offset.
const JOB: &str = r#"# Test: a can held beside a table leg.
units = "mm"
safety_factor = 5.0
[output]
candidates = 3
seed = 1
[[object]]
name = "can"
role = "held"
mass_kg = 0.3
center_of_mass = [0, {Y}, 10]
shape = { type = "cylinder", point = [0, {Y}, 0], axis = [0, 0, 1], diameter = 66 }
[[object]]
name = "leg"
role = "base"
shape = { type = "cylinder", point = [0, 0, 0], axis = [0, 0, 1], diameter = 40 }
"#;

fn job_text(y: f64) -> String {
    JOB.replace("{Y}", &format!("{y}"))
}

fn write_job(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn load_png(path: &Path) -> Image {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Image::decode_png(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

// ---------------------------------------------------------------------------------------------
// External tools: skipped when absent, a failure under CI=true (like `common::openscad_available`).

fn required_tool_missing(name: &str) {
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("{name} is not installed but CI=true: these checks must run");
    }
    eprintln!("skipped: {name} is not installed");
}

/// Chromium's path when it can be run (`chromium`, `chromium-browser`, `google-chrome` on PATH).
fn chromium() -> Option<PathBuf> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        let ok = std::process::Command::new(name).arg("--version").output().map(|o| o.status.success()).unwrap_or(false);
        if ok {
            return Some(PathBuf::from(name));
        }
    }
    required_tool_missing("chromium");
    None
}

/// True when `prusa-slicer` can be run.
fn prusa_slicer_available() -> bool {
    let ok = autoconnect::slicer::prusa_slicer_available();
    if !ok {
        required_tool_missing("prusa-slicer");
    }
    ok
}

// ---------------------------------------------------------------------------------------------
// Colour classes of pixels.

/// Hue (degrees), saturation and value of a pixel.
fn hsv(c: [u8; 3]) -> (f64, f64, f64) {
    let [r, g, b] = c.map(|x| x as f64 / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let s = if max > 0.0 { d / max } else { 0.0 };
    let h = if d <= 1e-9 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, s, max)
}

/// Pixels of `img` (inside `rect` = x, y, w, h when given) that are a shaded version of `c`:
/// same hue within 10 degrees, clearly saturated, not black.
fn count_hue(img: &Image, c: [u8; 3], rect: Option<(u32, u32, u32, u32)>) -> usize {
    let (h0, _, _) = hsv(c);
    let (x0, y0, w, h) = rect.unwrap_or((0, 0, img.width, img.height));
    let mut n = 0;
    for y in y0..(y0 + h).min(img.height) {
        for x in x0..(x0 + w).min(img.width) {
            let i = 3 * (y as usize * img.width as usize + x as usize);
            let (hh, s, v) = hsv([img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]);
            let dh = (hh - h0).abs().min(360.0 - (hh - h0).abs());
            if dh <= 10.0 && s >= 0.4 && v >= 0.2 {
                n += 1;
            }
        }
    }
    n
}

/// Mid-grey, unsaturated pixels (objects drawn grey), excluding near-white and text-dark.
fn count_grey(img: &Image) -> usize {
    img.rgb
        .chunks_exact(3)
        .filter(|p| {
            let (_, s, v) = hsv([p[0], p[1], p[2]]);
            s < 0.08 && (0.45..0.88).contains(&v)
        })
        .count()
}

/// Fraction of pixels that differ between two equally sized images.
fn changed_fraction(a: &Image, b: &Image) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let diff = a.rgb.chunks_exact(3).zip(b.rgb.chunks_exact(3)).filter(|(p, q)| p != q).count();
    diff as f64 / (a.width as f64 * a.height as f64)
}

/// Expected size of a titled 3-view picture with a legend line.
fn picture_size() -> (u32, u32) {
    use autoconnect::preview::scene::{LEGEND_H, TITLE_H};
    (VIEWS.len() as u32 * TILE_PX.0, TILE_PX.1 + TITLE_H + LEGEND_H)
}

fn assert_not_blank(img: &Image, what: &str) {
    let n = (img.width * img.height) as usize;
    let bg = n - img.count_unlike(Rgb::BACKGROUND);
    let white = n - img.count_unlike(Rgb::WHITE);
    let other = n - bg - white;
    assert!(!img.is_blank(), "{what}: blank");
    assert!(other as f64 > 0.05 * n as f64, "{what}: only {other} of {n} pixels are drawn");
    let mut colours = autoconnect::hashing::HashSet::default();
    for p in img.rgb.chunks_exact(3) {
        colours.insert([p[0], p[1], p[2]]);
    }
    assert!(colours.len() > 100, "{what}: only {} distinct colours (flat, unshaded?)", colours.len());
}

// ---------------------------------------------------------------------------------------------
// `autoconnect preview`

#[test]
fn the_placement_preview_shows_objects_shapes_gravity_and_changes_with_the_pose() {
    let d = tempfile::tempdir().unwrap();
    let a_job = write_job(d.path(), "a.toml", &job_text(70.0));
    let b_job = write_job(d.path(), "b.toml", &job_text(110.0));
    let (a_png, b_png) = (d.path().join("a.png"), d.path().join("b.png"));
    assert_eq!(autoconnect::commands::preview(&a_job, &a_png, false).unwrap(), 0);
    assert_eq!(autoconnect::commands::preview(&b_job, &b_png, false).unwrap(), 0);
    // An existing picture is kept without --force, replaced with it.
    let before = std::fs::read(&a_png).unwrap();
    assert!(autoconnect::commands::preview(&b_job, &a_png, false).is_err());
    assert_eq!(std::fs::read(&a_png).unwrap(), before);

    let (a, b) = (load_png(&a_png), load_png(&b_png));
    assert_eq!((a.width, a.height), picture_size());
    assert_not_blank(&a, "preview");
    // Gravity (red arrow) and the centre of mass (yellow marker) are drawn in every view.
    let tile_w = TILE_PX.0;
    for k in 0..VIEWS.len() as u32 {
        let tile = Some((k * tile_w, 0, tile_w, a.height));
        assert!(count_hue(&a, GRAVITY_COLOR, tile) > 30, "view {k}: no gravity arrow");
        assert!(count_hue(&a, COM_COLOR, tile) > 10, "view {k}: no centre-of-mass marker");
    }
    // Moving the can 40 mm changes the picture.
    let f = changed_fraction(&a, &b);
    assert!(f > 0.02, "only {:.3}% of the pixels changed when the can moved", f * 100.0);

    // The binary does the same and refuses a bad job with a message naming it.
    let exe = env!("CARGO_BIN_EXE_autoconnect");
    let c_png = d.path().join("c.png");
    let st = std::process::Command::new(exe).arg("preview").arg(&a_job).arg("--out").arg(&c_png).status().unwrap();
    assert!(st.success());
    assert_eq!(load_png(&c_png), a, "the CLI and the library draw the same picture");
    let bad = write_job(d.path(), "bad.toml", "units = \"mm\"\n");
    let out = std::process::Command::new(exe).arg("preview").arg(&bad).arg("--out").arg(d.path().join("x.png")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!d.path().join("x.png").exists());
}

#[test]
fn declared_free_directions_are_drawn_as_arrows() {
    let d = tempfile::tempdir().unwrap();
    let plain = write_job(d.path(), "plain.toml", &job_text(70.0));
    let free_text = job_text(70.0).replace("mass_kg = 0.3\n", "mass_kg = 0.3\nfree_directions = [[0, 0, 1]]\n");
    let free = write_job(d.path(), "free.toml", &free_text);
    let (p, f) = (d.path().join("p.png"), d.path().join("f.png"));
    autoconnect::commands::preview(&plain, &p, false).unwrap();
    autoconnect::commands::preview(&free, &f, false).unwrap();
    let blue = FREE_COLOR;
    let (np, nf) = (count_hue(&load_png(&p), blue, None), count_hue(&load_png(&f), blue, None));
    assert!(nf > np + 50, "free-direction arrow pixels: {np} without, {nf} with a declared direction");
}

// ---------------------------------------------------------------------------------------------
// `connect`: pictures, gallery, index.html

/// One `connect` run with previews, shared by the tests below (read-only).
struct Connected {
    _dir: tempfile::TempDir,
    out: PathBuf,
    report: serde_json::Value,
}

fn connected() -> &'static Connected {
    static C: OnceLock<Connected> = OnceLock::new();
    C.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let job = autoconnect::job::parse_job(&job_text(70.0), None).unwrap();
        let out = dir.path().join("out");
        let opts = ConnectOptions { out_dir: out.clone(), force: false, engine: Some(Engine::Embedded), previews: true, progress: false, only_valid: false, slice: false };
        pipeline::connect(&job, &opts).unwrap_or_else(|e| panic!("connect: {e}"));
        let report = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
        Connected { _dir: dir, out, report }
    })
}

fn candidates(c: &Connected) -> Vec<serde_json::Value> {
    let v = c.report["candidates"].as_array().unwrap().clone();
    assert!(!v.is_empty(), "no candidates");
    v
}

#[test]
fn every_candidate_gets_a_picture_with_grey_objects_and_a_coloured_connector() {
    let c = connected();
    let cands = candidates(c);
    let mut pictures = Vec::new();
    for cand in &cands {
        let id = cand["id"].as_str().unwrap();
        let img = load_png(&c.out.join(id).join("preview.png"));
        assert_eq!((img.width, img.height), picture_size(), "{id}");
        assert_not_blank(&img, id);
        let (held, base) = (count_hue(&img, HOLDER_COLOR, None), count_hue(&img, BASE_HOLDER_COLOR, None));
        let (rod, grey) = (count_hue(&img, ROD_COLOR, None), count_grey(&img));
        // Each side's holder in its own colour, the rod in another, the objects grey.
        assert!(held > 1000, "{id}: {held} pixels in the held side's holder colour");
        assert!(base > 1000, "{id}: {base} pixels in the base side's holder colour");
        assert!(rod > 100, "{id}: {rod} rod-coloured pixels");
        assert!(grey > 2000, "{id}: {grey} grey object pixels");
        // Every view shows the connector.
        for k in 0..VIEWS.len() as u32 {
            let tile = Some((k * TILE_PX.0, 0, TILE_PX.0, img.height));
            assert!(count_hue(&img, HOLDER_COLOR, tile) > 150, "{id} view {k}: no held-side holder");
            assert!(count_hue(&img, BASE_HOLDER_COLOR, tile) > 150, "{id} view {k}: no base-side holder");
        }
        pictures.push(img);
    }
    // Different candidates look different.
    for i in 1..pictures.len() {
        let f = changed_fraction(&pictures[0], &pictures[i]);
        assert!(f > 0.005, "candidate 1 and {} have the same picture ({:.3}% differ)", i + 1, f * 100.0);
    }

    // The contact sheet holds every picture: size of the grid, each cell as in its file.
    let sheet = load_png(&c.out.join("gallery.png"));
    let cols = SHEET_COLUMNS.min(cands.len()) as u32;
    let rows = (cands.len() as u32).div_ceil(cols);
    let (w, h) = picture_size();
    let gap = 8;
    assert_eq!((sheet.width, sheet.height), (gap + cols * (w + gap), gap + rows * (h + CAPTION_H + gap)));
    for (k, pic) in pictures.iter().enumerate() {
        let (cx, cy) = (gap + (k as u32 % cols) * (w + gap), gap + (k as u32 / cols) * (h + CAPTION_H + gap));
        let mut cell = Image::new(w, h, Rgb::WHITE);
        for y in 0..h {
            for x in 0..w {
                cell.set(x as i64, y as i64, sheet.get((cx + x) as i64, (cy + y) as i64).unwrap());
            }
        }
        assert_eq!(&cell, pic, "gallery cell {k} is not candidate {}'s picture", k + 1);
    }
}

/// Runs the binary on `args` (in `dir`) and returns its stderr; panics when it fails.
fn run_cli(dir: &Path, args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autoconnect")).current_dir(dir).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "autoconnect {args:?}: {err}");
    err
}

#[test]
fn the_demo_writes_pictures_gallery_and_page_for_every_candidate() {
    let d = tempfile::tempdir().unwrap();
    run_cli(d.path(), &["demo", "--out", "demo"]);
    let out = d.path().join("demo");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let cands = report["candidates"].as_array().unwrap();
    assert!(!cands.is_empty());
    for c in cands {
        let id = c["id"].as_str().unwrap();
        let img = load_png(&out.join(id).join("preview.png"));
        assert_eq!((img.width, img.height), picture_size(), "{id}");
        assert_not_blank(&img, id);
        assert!(count_hue(&img, HOLDER_COLOR, None) > 1000 && count_hue(&img, BASE_HOLDER_COLOR, None) > 1000, "{id}: holders");
    }
    assert!(load_png(&out.join("gallery.png")).width > picture_size().0);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert_eq!(html.matches("<article class=\"card\"").count(), cands.len());
    // `demo` slices every valid candidate's parts (as laid flat) with PrusaSlicer; an invalid one
    // is not sliced.
    if prusa_slicer_available() {
        for c in cands {
            let (id, print) = (c["id"].as_str().unwrap(), &c["print"]);
            let est = &print["estimate"];
            if c["valid"] != true {
                assert!(est.is_null(), "{id}: an invalid candidate was sliced");
                continue;
            }
            assert!(est["failures"].as_array().unwrap().is_empty(), "{id}: {est}");
            let parts = est["parts"].as_array().unwrap();
            assert_eq!(parts.len(), print["parts"].as_array().unwrap().len(), "{id}: every part sliced");
            for p in parts {
                assert!(p["print_time_s"].as_f64().unwrap() > 0.0 && p["filament_g"].as_f64().unwrap() > 0.0, "{id}: {p}");
            }
            let total: f64 = parts.iter().map(|p| p["print_time_s"].as_f64().unwrap()).sum();
            assert!((est["total_time_s"].as_f64().unwrap() - total).abs() < 1e-6, "{id}");
        }
        assert!(html.contains("<p class=\"estimate\">PrusaSlicer: "), "no estimate on the page");
    }
}

#[test]
fn a_printed_object_is_drawn_in_the_shell_colour_and_not_as_a_grey_ghost() {
    let d = tempfile::tempdir().unwrap();
    let job = common::shared().join("jobs/bunny-window.toml");
    run_cli(d.path(), &["connect", job.to_str().unwrap(), "--out", "bunny", "-q", "--no-slice"]);
    let img = load_png(&d.path().join("bunny/c01/preview.png"));
    assert_eq!((img.width, img.height), picture_size());
    let (shell, cup, rod) = (count_hue(&img, SHELL_COLOR, None), count_hue(&img, BASE_HOLDER_COLOR, None), count_hue(&img, ROD_COLOR, None));
    assert!(shell > 3000, "printed bunny: {shell} shell-coloured pixels");
    assert!(cup > 3000, "suction cup: {cup} pixels");
    assert!(rod > 300, "rod: {rod} pixels");
    // The printed bunny is not veiled by its own grey ghost: its pixels are clean shades of blue.
    let veiled = img
        .rgb
        .chunks_exact(3)
        .filter(|p| {
            let (h, s, v) = hsv([p[0], p[1], p[2]]);
            (200.0..230.0).contains(&h) && (0.1..0.3).contains(&s) && v > 0.3
        })
        .count();
    assert!(veiled * 4 < shell, "{veiled} greyish-blue pixels against {shell} blue ones");
}

#[test]
fn index_html_is_self_contained_and_lists_every_candidate_with_its_numbers_and_commands() {
    let c = connected();
    let html = std::fs::read_to_string(c.out.join("index.html")).unwrap();
    let lower = html.to_ascii_lowercase();
    for bad in ["http://", "https://", "//cdn", "<script src", "<link", "@import", "@font-face", "url("] {
        assert!(!lower.contains(bad), "index.html contains {bad:?}");
    }
    // Every src/href is a relative path to a file in the folder (or an in-page anchor).
    for attr in ["src=\"", "href=\""] {
        for part in html.split(attr).skip(1) {
            let link = &part[..part.find('"').unwrap()];
            if link.starts_with('#') {
                continue;
            }
            assert!(c.out.join(link).is_file(), "{attr}{link}\" does not exist");
        }
    }
    for cand in candidates(c) {
        let id = cand["id"].as_str().unwrap();
        assert!(html.contains(&format!("src=\"{id}/preview.png\"")), "{id}: no picture");
        for h in cand["holders"].as_array().unwrap() {
            assert!(html.contains(h["type"].as_str().unwrap()), "{id}: holder type missing");
        }
        let vol = cand["volume_mm3"].as_f64().unwrap();
        let shown = format!("{:.0}", vol);
        let grouped = if shown.len() > 3 { format!("{}\u{2009}{}", &shown[..shown.len() - 3], &shown[shown.len() - 3..]) } else { shown };
        assert!(html.contains(&grouped), "{id}: volume {vol} not shown");
        assert!(html.contains(&format!("{:.1} g", cand["mass_g"].as_f64().unwrap())), "{id}: mass");
        assert!(html.contains(&format!("{:.2} mm", cand["rod"]["radius_mm"].as_f64().unwrap())), "{id}: rod radius");
        if let Some(g) = cand["grip_margin"].as_f64() {
            assert!(html.contains(&format!("{g:.2}×")), "{id}: grip margin");
        }
        let asm = cand["files"]["assembly"].as_str().unwrap();
        assert!(html.contains(&format!("openscad {asm}")), "{id}: OpenSCAD command");
        assert!(html.contains(&format!("autoconnect render {asm} --out")), "{id}: render command");
        assert!(html.contains("prusa-slicer --export-gcode"), "{id}: slicing command");
    }
    assert!(html.contains("Free directions"));
    // No trace of the staging folder connect writes into before moving it into place.
    assert!(!html.contains(".autoconnect-"), "index.html names the staging folder");
}

#[test]
fn index_html_loads_in_headless_chromium_without_errors_and_shows_the_pictures() {
    let Some(chromium) = chromium() else { return };
    let c = connected();
    let d = tempfile::tempdir().unwrap();
    let mut browser = cdp::Browser::launch(&chromium, d.path()).unwrap_or_else(|e| panic!("chromium: {e}"));

    // Control: the checker does see a broken page (missing picture, console error, thrown
    // exception, a network request), so the clean result below means something.
    let bad = d.path().join("bad.html");
    std::fs::write(
        &bad,
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>bad</title></head><body>\
         <img src=\"missing.png\"><script>console.error('boom');</script>\
         <script>undefinedFunction();</script><img src=\"http://127.0.0.1:9/x.png\"></body></html>",
    )
    .unwrap();
    let r = browser.load(&bad, 1000).unwrap();
    let all = r.problems.join("\n");
    assert!(all.contains("boom"), "console.error not seen:\n{all}");
    assert!(all.contains("undefinedFunction"), "exception not seen:\n{all}");
    assert!(all.contains("missing.png"), "failed request not seen:\n{all}");
    assert!(all.contains("127.0.0.1:9"), "network request not seen:\n{all}");

    let r = browser.load(&c.out.join("index.html"), 1400).unwrap();
    assert!(r.problems.is_empty(), "index.html in Chromium:\n{}", r.problems.join("\n"));
    let valid = candidates(c).iter().filter(|x| x["valid"] == true).count();
    assert!(valid > 0, "17 mm between can and leg leaves room for the clamps");
    assert_eq!(r.text.matches("Valid: the final mesh passed every check").count(), valid);
    // The page tells where it is (its folder, for the commands), wherever it was moved.
    let here = std::fs::canonicalize(&c.out).unwrap().display().to_string();
    assert!(r.text.contains(&format!("cd '{here}'")), "no 'cd {here}' on the page");
    let cands = candidates(c);
    assert_eq!(r.images.len(), cands.len(), "images on the page: {:?}", r.images);
    let shot = Image::decode_png(&r.screenshot).unwrap();
    for (k, img) in r.images.iter().enumerate() {
        assert!(img.natural_width > 0, "image {k} did not decode: {img:?}");
        assert!(img.src.ends_with(&format!("{}/preview.png", cands[k]["id"].as_str().unwrap())), "{img:?}");
        // The picture is on screen: its rectangle of the screenshot shows the holder colour.
        let rect = (img.x.max(0.0) as u32, img.y.max(0.0) as u32, img.w as u32, img.h as u32);
        assert!(rect.1 + rect.3 <= shot.height, "image {k} {rect:?} outside the screenshot {}x{}", shot.width, shot.height);
        let n = count_hue(&shot, HOLDER_COLOR, Some(rect));
        assert!(n > 500, "image {k} at {rect:?}: {n} holder-coloured pixels in the screenshot");
    }
    // Outside the pictures the page has no holder colour (it is the pictures we saw).
    let mut masked = shot.clone();
    for img in &r.images {
        masked.fill_rect(img.x as i64, img.y as i64, img.w as i64 + 1, img.h as i64 + 1, Rgb::WHITE);
    }
    assert!(count_hue(&masked, HOLDER_COLOR, None) < 50);
    browser.close();
}

/// Was: 8 of 9 free-form hammer candidates warned "cannot slide out" on the terminal, yet
/// index.html showed them like good ones, c01 first. Here the peg (free to lift along +z) is
/// held under a bar that its own connector puts in the way, so every candidate fails the
/// slide-out or clearance check: the page must say INVALID on each card with the reason.
#[test]
fn a_failing_free_form_candidate_is_shown_as_invalid_on_the_page_in_headless_chromium() {
    let Some(chromium) = chromium() else { return };
    let d = tempfile::tempdir().unwrap();
    let text = format!(
        "units = \"mm\"\nsafety_factor = 3.0\n[output]\ncandidates = 2\ngenerated = 4\nseed = 3\n\
         [[object]]\nname = \"peg\"\nrole = \"held\"\nmesh = \"{}\"\nmesh_units = \"m\"\nmass_kg = 0.05\n\
         holder = \"free_form\"\nfree_directions = [[0, 0, 1]]\nholdability_threshold = 0.05\n\
         [[object]]\nname = \"bar\"\nrole = \"base\"\n\
         shape = {{ type = \"cylinder\", point = [0, 0, 75], axis = [1, 0, 0], diameter = 25 }}\n",
        common::shared_mesh("public/peg.obj").display()
    );
    let job = autoconnect::job::parse_job(&text, Some(&d.path().join("job.toml"))).unwrap();
    let out = d.path().join("out");
    let opts = ConnectOptions { out_dir: out.clone(), force: false, engine: Some(Engine::Embedded), previews: true, progress: false, only_valid: false, slice: false };
    pipeline::connect(&job, &opts).unwrap_or_else(|e| panic!("connect: {}", autoconnect::error::chain(&e)));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let cands = report["candidates"].as_array().unwrap();
    assert!(!cands.is_empty());
    assert!(cands.iter().all(|c| c["valid"] == false), "the bar is in the peg's way: {cands:?}");

    let mut browser = cdp::Browser::launch(&chromium, d.path()).unwrap_or_else(|e| panic!("chromium: {e}"));
    let r = browser.load(&out.join("index.html"), 1400).unwrap();
    assert!(r.problems.is_empty(), "index.html in Chromium:\n{}", r.problems.join("\n"));
    assert!(!r.text.contains("Valid: the final mesh passed"), "a failing candidate is shown as valid");
    assert_eq!(r.text.matches("INVALID: do not print this design").count(), cands.len(), "{}", r.text);
    for c in cands {
        for f in c["failed_checks"].as_array().unwrap() {
            let detail = f["detail"].as_str().unwrap();
            assert!(r.text.contains(detail), "{}: '{detail}' is not on the page", c["id"]);
        }
    }
    browser.close();
}

// ---------------------------------------------------------------------------------------------
// `pick`

/// The triangles of `m` as sorted corner coordinates (f32, as in STL), in a canonical order:
/// equal for meshes with the same triangles whatever their vertex and triangle order.
fn triangle_set(m: &autoconnect::mesh::Mesh) -> Vec<[[u32; 3]; 3]> {
    let mut v: Vec<[[u32; 3]; 3]> = m
        .triangles
        .iter()
        .map(|t| {
            let c = t.map(|i| {
                let p = m.vertices[i as usize];
                [p.x as f32, p.y as f32, p.z as f32].map(f32::to_bits)
            });
            // Rotate so the smallest corner is first (keeps the orientation).
            let k = (0..3).min_by_key(|&k| c[k]).unwrap();
            [c[k], c[(k + 1) % 3], c[(k + 2) % 3]]
        })
        .collect();
    v.sort_unstable();
    v
}

#[test]
fn pick_writes_the_assembly_render_watertight_as_stl_and_3mf() {
    let c = connected();
    let cands = candidates(c);
    let cand = cands.last().unwrap();
    let id = cand["id"].as_str().unwrap();
    let d = tempfile::tempdir().unwrap();
    let (stl, tmf) = (d.path().join("pick.stl"), d.path().join("pick.3mf"));
    assert_eq!(autoconnect::commands::pick(&c.out, id, &stl, false).unwrap(), 0);
    assert_eq!(autoconnect::commands::pick(&c.out, id, &tmf, false).unwrap(), 0);

    // What every writer writes: the render's cleaned triangle list (f32-welded; a sliver flipped).
    let rendered = autoconnect::mesh::clean::for_writing(
        &render::render_file(&c.out.join(cand["files"]["assembly"].as_str().unwrap()), &[], Engine::Embedded).unwrap(),
    );
    for path in [&stl, &tmf] {
        let m = io::load(path).unwrap();
        let rep = check::inspect(&m);
        assert!(rep.printable(), "{}: {:?}", path.display(), rep.problems());
        assert_eq!(rep.triangles, rendered.triangles.len(), "{}", path.display());
        let rv = rendered.volume();
        assert!((rep.volume - rv).abs() <= 1e-6 * rv, "{}: volume {} vs render {}", path.display(), rep.volume, rv);
        let (a, b) = (m.bbox(), rendered.bbox());
        assert!((a.min - b.min).norm() < 1e-3 && (a.max - b.max).norm() < 1e-3, "{}: bbox", path.display());
    }
    // The same triangles as the mesh connect wrote for the candidate.
    let connect_stl = io::load(&c.out.join(cand["files"]["stl"].as_str().unwrap())).unwrap();
    let picked = io::load(&stl).unwrap();
    assert_eq!(triangle_set(&picked), triangle_set(&connect_stl), "pick and connect wrote different meshes");
    assert_eq!(triangle_set(&picked), triangle_set(&rendered), "pick's mesh is not the assembly's render");

    // Refusals: existing file without --force, unknown id (naming the ones there are), wrong extension.
    assert!(autoconnect::commands::pick(&c.out, id, &stl, false).is_err());
    let e = autoconnect::commands::pick(&c.out, "c99", &d.path().join("x.stl"), false).unwrap_err().to_string();
    assert!(e.contains("c99") && e.contains(cands[0]["id"].as_str().unwrap()), "{e}");
    assert!(autoconnect::commands::pick(&c.out, id, &d.path().join("x.obj"), false).is_err());
    assert!(!d.path().join("x.stl").exists() && !d.path().join("x.obj").exists());
}

#[test]
fn prusa_slicer_reads_the_picked_mesh_as_manifold_and_estimates_time_and_filament() {
    if !prusa_slicer_available() {
        return;
    }
    let c = connected();
    let cand = &candidates(c)[0];
    let id = cand["id"].as_str().unwrap();
    let d = tempfile::tempdir().unwrap();
    let stl = d.path().join("pick.stl");
    // The CLI prints the estimate.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autoconnect"))
        .arg("pick")
        .arg(&c.out)
        .arg(id)
        .arg("--out")
        .arg(&stl)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("PrusaSlicer:") && err.contains("manifold: yes"), "{err}");

    let e = autoconnect::slicer::slice_estimate(&stl).unwrap_or_else(|e| panic!("{e}"));
    assert!(e.manifold, "{e:?}");
    assert_eq!(e.open_edges.unwrap_or(0), 0);
    assert!(e.print_time_s > 60.0, "{e:?}");
    let vol = cand["volume_mm3"].as_f64().unwrap();
    if let Some(v) = e.mesh_volume_mm3 {
        assert!((v - vol).abs() < 0.01 * vol, "PrusaSlicer volume {v} vs report {vol}");
    }
    // Perimeters plus 20 % infill: some, but not more than, the solid volume.
    assert!(e.filament_cm3 * 1000.0 > 0.15 * vol && e.filament_cm3 * 1000.0 < 1.2 * vol, "{e:?} for {vol} mm^3");
    assert!((e.filament_g - e.filament_cm3 * autoconnect::slicer::PLA_DENSITY_G_CM3).abs() < 0.05 * e.filament_g + 0.02);
    // A mesh with a hole is not manifold to PrusaSlicer either.
    let mut m = io::load(&stl).unwrap();
    m.triangles.truncate(m.triangles.len() - 3);
    let holed = d.path().join("holed.stl");
    std::fs::write(&holed, io::stl_bytes(&m)).unwrap();
    if let Ok(e) = autoconnect::slicer::slice_estimate(&holed) {
        assert!(!e.manifold, "a mesh with three triangles removed reads as manifold: {e:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// A minimal Chrome DevTools protocol client (WebSocket over TCP, no extra crates).

mod cdp {
    use serde_json::{json, Value};
    use std::io::{BufRead, BufReader, Read, Write};
    use std::net::TcpStream;
    use std::path::Path;
    use std::process::{Child, Command, Stdio};
    use std::time::{Duration, Instant};

    /// One `<img>` of the loaded page: where it is (CSS pixels) and whether it decoded.
    #[derive(Debug)]
    pub struct PageImage {
        pub src: String,
        pub natural_width: u64,
        pub x: f64,
        pub y: f64,
        pub w: f64,
        pub h: f64,
    }

    /// What loading a page showed.
    pub struct Loaded {
        /// Console errors/warnings, exceptions, log errors, failed and non-local requests.
        pub problems: Vec<String>,
        /// The page's images, in document order.
        pub images: Vec<PageImage>,
        /// A PNG screenshot of the whole page.
        pub screenshot: Vec<u8>,
        /// The page's visible text (`document.body.innerText`).
        pub text: String,
    }

    pub struct Browser {
        child: Child,
        ws: TcpStream,
        next_id: u64,
        /// Events received while waiting for a reply.
        events: Vec<Value>,
    }

    fn read_frame(s: &mut TcpStream) -> std::io::Result<(u8, Vec<u8>)> {
        let mut h = [0u8; 2];
        s.read_exact(&mut h)?;
        let mut len = (h[1] & 0x7f) as u64;
        if len == 126 {
            let mut b = [0u8; 2];
            s.read_exact(&mut b)?;
            len = u16::from_be_bytes(b) as u64;
        } else if len == 127 {
            let mut b = [0u8; 8];
            s.read_exact(&mut b)?;
            len = u64::from_be_bytes(b);
        }
        let mask = if h[1] & 0x80 != 0 {
            let mut m = [0u8; 4];
            s.read_exact(&mut m)?;
            Some(m)
        } else {
            None
        };
        let mut data = vec![0u8; len as usize];
        s.read_exact(&mut data)?;
        if let Some(m) = mask {
            for (i, b) in data.iter_mut().enumerate() {
                *b ^= m[i % 4];
            }
        }
        Ok((h[0], data))
    }

    fn write_frame(s: &mut TcpStream, opcode: u8, data: &[u8]) -> std::io::Result<()> {
        let mut f = vec![0x80 | opcode];
        let n = data.len();
        if n < 126 {
            f.push(0x80 | n as u8);
        } else if n < 65536 {
            f.push(0x80 | 126);
            f.extend_from_slice(&(n as u16).to_be_bytes());
        } else {
            f.push(0x80 | 127);
            f.extend_from_slice(&(n as u64).to_be_bytes());
        }
        let mask = [0x37, 0xa1, 0x5c, 0x09];
        f.extend_from_slice(&mask);
        f.extend(data.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        s.write_all(&f)
    }

    /// Decodes standard base64 (padding optional, whitespace ignored).
    pub fn base64_decode(s: &str) -> Vec<u8> {
        let val = |c: u8| match c {
            b'A'..=b'Z' => Some(c - b'A'),
            b'a'..=b'z' => Some(c - b'a' + 26),
            b'0'..=b'9' => Some(c - b'0' + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        };
        let mut out = Vec::with_capacity(s.len() * 3 / 4);
        let (mut acc, mut bits) = (0u32, 0);
        for v in s.bytes().filter_map(val) {
            acc = (acc << 6) | v as u32;
            bits += 6;
            if bits >= 8 {
                bits -= 8;
                out.push((acc >> bits) as u8);
            }
        }
        out
    }

    impl Browser {
        /// Starts headless Chromium with a fresh profile in `tmp` and connects to its DevTools.
        pub fn launch(exe: &Path, tmp: &Path) -> Result<Browser, String> {
            let mut child = Command::new(exe)
                .args([
                    "--headless",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--disable-quic",
                    "--no-first-run",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--disable-extensions",
                    "--remote-debugging-port=0",
                    "--remote-allow-origins=*",
                ])
                .arg(format!("--user-data-dir={}", tmp.join("profile").display()))
                .arg("about:blank")
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(|e| e.to_string())?;
            let stderr = child.stderr.take().unwrap();
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                    if let Some(i) = line.find("ws://") {
                        let _ = tx.send(line[i..].trim().to_string());
                    }
                }
            });
            let url = match rx.recv_timeout(Duration::from_secs(60)) {
                Ok(u) => u,
                Err(_) => {
                    let _ = child.kill();
                    return Err("no 'DevTools listening on ws://' line within 60 s".into());
                }
            };
            let rest = url.trim_start_matches("ws://");
            let (host, path) = rest.split_at(rest.find('/').unwrap());
            let mut ws = TcpStream::connect(host).map_err(|e| format!("{host}: {e}"))?;
            ws.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
            let req = format!(
                "GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
                 Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
            );
            ws.write_all(req.as_bytes()).map_err(|e| e.to_string())?;
            let mut head = Vec::new();
            let mut b = [0u8; 1];
            while !head.ends_with(b"\r\n\r\n") {
                ws.read_exact(&mut b).map_err(|e| format!("handshake: {e}"))?;
                head.push(b[0]);
            }
            let head = String::from_utf8_lossy(&head);
            if !head.starts_with("HTTP/1.1 101") {
                return Err(format!("handshake refused: {head}"));
            }
            Ok(Browser { child, ws, next_id: 1, events: Vec::new() })
        }

        fn recv(&mut self) -> Result<Value, String> {
            let mut msg = Vec::new();
            loop {
                let (h, data) = read_frame(&mut self.ws).map_err(|e| format!("read: {e}"))?;
                match h & 0x0f {
                    0x8 => return Err("DevTools closed the connection".into()),
                    0x9 => write_frame(&mut self.ws, 0xA, &data).map_err(|e| e.to_string())?,
                    0xA => {}
                    _ => {
                        msg.extend_from_slice(&data);
                        if h & 0x80 != 0 {
                            return serde_json::from_slice(&msg).map_err(|e| e.to_string());
                        }
                    }
                }
            }
        }

        /// Sends a command (to `session` when given) and waits for its reply.
        fn call(&mut self, session: Option<&str>, method: &str, params: Value) -> Result<Value, String> {
            let id = self.next_id;
            self.next_id += 1;
            let mut m = json!({"id": id, "method": method, "params": params});
            if let Some(s) = session {
                m["sessionId"] = json!(s);
            }
            write_frame(&mut self.ws, 0x1, m.to_string().as_bytes()).map_err(|e| e.to_string())?;
            loop {
                let v = self.recv()?;
                if v["id"].as_u64() == Some(id) {
                    if let Some(e) = v.get("error") {
                        return Err(format!("{method}: {e}"));
                    }
                    return Ok(v["result"].clone());
                }
                self.events.push(v);
            }
        }

        /// Opens `page` in a new tab `width` CSS pixels wide, waits for its load event (and a
        /// moment for late errors), and returns what happened plus a full-page screenshot.
        pub fn load(&mut self, page: &Path, width: u32) -> Result<Loaded, String> {
            let target = self.call(None, "Target.createTarget", json!({"url": "about:blank"}))?;
            let target_id = target["targetId"].as_str().unwrap().to_string();
            let att = self.call(None, "Target.attachToTarget", json!({"targetId": target_id, "flatten": true}))?;
            let s = att["sessionId"].as_str().unwrap().to_string();
            let s = Some(s.as_str());
            for m in ["Runtime.enable", "Log.enable", "Network.enable", "Page.enable"] {
                self.call(s, m, json!({}))?;
            }
            self.call(s, "Emulation.setDeviceMetricsOverride", json!({"width": width, "height": 900, "deviceScaleFactor": 1, "mobile": false}))?;
            self.events.clear();
            let url = format!("file://{}", std::fs::canonicalize(page).map_err(|e| e.to_string())?.display());
            self.call(s, "Page.navigate", json!({"url": url}))?;
            let start = Instant::now();
            let mut loaded_at = None;
            let mut problems = Vec::new();
            let mut i = 0;
            loop {
                while i < self.events.len() {
                    let ev = self.events[i].clone();
                    i += 1;
                    if ev["sessionId"].as_str() != s {
                        continue;
                    }
                    let p = &ev["params"];
                    match ev["method"].as_str().unwrap_or("") {
                        "Page.loadEventFired" => loaded_at = loaded_at.or(Some(Instant::now())),
                        "Runtime.consoleAPICalled" => {
                            let kind = p["type"].as_str().unwrap_or("");
                            if matches!(kind, "error" | "warning" | "assert") {
                                let args: Vec<String> = p["args"].as_array().into_iter().flatten().map(|a| a["value"].to_string()).collect();
                                problems.push(format!("console.{kind}: {}", args.join(" ")));
                            }
                        }
                        "Runtime.exceptionThrown" => {
                            let d = &p["exceptionDetails"];
                            problems.push(format!("exception: {} {}", d["text"], d["exception"]["description"]));
                        }
                        "Log.entryAdded" => {
                            let e = &p["entry"];
                            if matches!(e["level"].as_str(), Some("error" | "warning")) {
                                problems.push(format!("log {}: {} {}", e["level"], e["text"], e["url"]));
                            }
                        }
                        "Network.requestWillBeSent" => {
                            let u = p["request"]["url"].as_str().unwrap_or("");
                            if !(u.starts_with("file://") || u.starts_with("data:") || u == "about:blank") {
                                problems.push(format!("network request: {u}"));
                            }
                        }
                        "Network.loadingFailed" => {
                            problems.push(format!("failed request {}: {}", p["requestId"], p["errorText"]));
                        }
                        "Network.responseReceived" => {
                            let r = &p["response"];
                            let st = r["status"].as_f64().unwrap_or(0.0);
                            if st >= 400.0 {
                                problems.push(format!("HTTP {st}: {}", r["url"]));
                            }
                        }
                        _ => {}
                    }
                }
                if loaded_at.is_some_and(|t| t.elapsed() > Duration::from_millis(500)) {
                    break;
                }
                if start.elapsed() > Duration::from_secs(60) {
                    return Err(format!("{url}: no load event within 60 s"));
                }
                // Drain events; a short evaluate round-trips so we don't block on a silent page.
                self.call(s, "Runtime.evaluate", json!({"expression": "1"}))?;
                std::thread::sleep(Duration::from_millis(50));
            }
            // Failed requests carry only an id: name them by their URL.
            let mut urls = autoconnect::hashing::HashMap::default();
            for ev in &self.events {
                if ev["method"] == "Network.requestWillBeSent" {
                    urls.insert(ev["params"]["requestId"].to_string(), ev["params"]["request"]["url"].to_string());
                }
            }
            for p in &mut problems {
                if let Some(rest) = p.strip_prefix("failed request ") {
                    let (rid, why) = rest.split_once(": ").unwrap_or((rest, ""));
                    *p = format!("failed request {} {why}", urls.get(rid).cloned().unwrap_or_else(|| rid.to_string()));
                }
            }
            let js = "JSON.stringify(Array.from(document.images).map(function(i){var r=i.getBoundingClientRect();\
                      return {src:i.src,nw:i.naturalWidth,x:r.left+window.scrollX,y:r.top+window.scrollY,w:r.width,h:r.height};}))";
            let v = self.call(s, "Runtime.evaluate", json!({"expression": js, "returnByValue": true}))?;
            let list: Value = serde_json::from_str(v["result"]["value"].as_str().unwrap_or("[]")).map_err(|e| e.to_string())?;
            let images = list
                .as_array()
                .unwrap()
                .iter()
                .map(|i| PageImage {
                    src: i["src"].as_str().unwrap_or("").to_string(),
                    natural_width: i["nw"].as_u64().unwrap_or(0),
                    x: i["x"].as_f64().unwrap_or(0.0),
                    y: i["y"].as_f64().unwrap_or(0.0),
                    w: i["w"].as_f64().unwrap_or(0.0),
                    h: i["h"].as_f64().unwrap_or(0.0),
                })
                .collect();
            let v = self.call(s, "Runtime.evaluate", json!({"expression": "document.body.innerText", "returnByValue": true}))?;
            let text = v["result"]["value"].as_str().unwrap_or("").to_string();
            let m = self.call(s, "Page.getLayoutMetrics", json!({}))?;
            let size = &m["cssContentSize"];
            let (cw, ch) = (size["width"].as_f64().unwrap_or(width as f64), size["height"].as_f64().unwrap_or(900.0));
            let shot = self.call(
                s,
                "Page.captureScreenshot",
                json!({"format": "png", "captureBeyondViewport": true, "clip": {"x": 0, "y": 0, "width": cw, "height": ch, "scale": 1}}),
            )?;
            let screenshot = base64_decode(shot["data"].as_str().unwrap_or(""));
            self.call(None, "Target.closeTarget", json!({"targetId": target_id}))?;
            Ok(Loaded { problems, images, screenshot, text })
        }

        /// Closes the browser (and kills it if it does not exit).
        pub fn close(mut self) {
            let _ = self.call(None, "Browser.close", json!({}));
            let t = Instant::now();
            while t.elapsed() < Duration::from_secs(10) {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    impl Drop for Browser {
        fn drop(&mut self) {
            if let Ok(None) = self.child.try_wait() {
                let _ = self.child.kill();
                let _ = self.child.wait();
            }
        }
    }
}
