//! `osteon view` and `osteon demo`: the viewer server (crate osteon-viewer) started,
//! its URL printed, a browser opened or a screenshot taken.

use crate::commands::{options, usage, Result};
use crate::{ReadArgs, RigMethod, ServeArgs, ViewMethod};
use osteon::io::gltf::{write_gltf, GltfOutput};
use osteon_viewer::{browser, LoadOptions, Loaded, Options, Viewer, WeightMethod};
use std::io::Write;
use std::path::{Path, PathBuf};

pub struct ViewArgs<'a> {
    pub files: &'a [PathBuf],
    pub skeleton: Option<PathBuf>,
    pub rest: Option<PathBuf>,
    pub fps: f64,
    pub weights: RigMethod,
    pub screenshot: Option<&'a Path>,
    pub time: f64,
    pub size: &'a str,
    pub method: ViewMethod,
    pub steer: bool,
    pub serve: &'a ServeArgs,
}

fn viewer_options(serve: &ServeArgs, load: LoadOptions, steer: bool) -> Options {
    Options {
        port: serve.port,
        max_upload: serve.max_upload_mib.saturating_mul(1 << 20),
        load,
        steer,
    }
}

fn method_name(m: ViewMethod) -> &'static str {
    match m {
        ViewMethod::Lbs => "lbs",
        ViewMethod::Dqs => "dqs",
        ViewMethod::Cor => "cor",
        ViewMethod::DeltaMush => "delta-mush",
        ViewMethod::DirectDeltaMush => "direct-delta-mush",
        ViewMethod::Side => "side",
    }
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let parsed = s
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
    let Some((w, h)): Option<(u32, u32)> = parsed else {
        return usage(format!(
            "--size {s:?}: expected WIDTHxHEIGHT, for example 1280x720"
        ));
    };
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return usage(format!(
            "--size {s:?}: each side between 16 and 8192 pixels"
        ));
    }
    Ok((w, h))
}

/// Prints what loading gave; returns how many files failed.
fn report(loaded: &[Loaded]) -> usize {
    let mut failed = 0;
    for l in loaded {
        match l {
            Loaded::Ready { name, notes } => {
                for n in notes {
                    eprintln!("{name}: {n}");
                }
            }
            Loaded::Failed { error, .. } => {
                eprintln!("osteon: error: {error}");
                failed += 1;
            }
        }
    }
    failed
}

/// Prints the URL (first thing on stdout: a script may wait for it) and opens a
/// browser when asked and there is a display.
fn announce(v: &Viewer, serve: &ServeArgs, method: ViewMethod) -> Result<()> {
    let url = match method {
        ViewMethod::Lbs => v.url(),
        m => format!("{}?method={}", v.url(), method_name(m)),
    };
    println!("osteon viewer: {url}  (Ctrl-C to stop)");
    std::io::stdout().flush()?;
    if !serve.no_open && !browser::open(&url) {
        eprintln!("no display to open a browser on: open {url} yourself");
    }
    Ok(())
}

/// Says what loading gave as it ends, then serves until Ctrl-C.
fn serve(v: Viewer) -> Result<u8> {
    report(&v.wait_loaded());
    v.serve_until_ctrl_c();
    Ok(0)
}

pub fn view(a: &ViewArgs<'_>, r: &ReadArgs) -> Result<u8> {
    let load = LoadOptions {
        skeleton: a.skeleton.clone(),
        rest: a.rest.clone(),
        sequence_fps: Some(a.fps),
        weights: match a.weights {
            RigMethod::Heat => WeightMethod::Heat,
            RigMethod::Distance => WeightMethod::Distance,
        },
        bvh: options(r),
    };
    if !(a.time.is_finite() && a.time >= 0.0) {
        return usage(format!(
            "--time must be a time in seconds, found {}",
            a.time
        ));
    }
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return usage(format!("--fps {}: expected a positive frame rate", a.fps));
    }
    let size = parse_size(a.size)?;
    if a.steer && !a.files.iter().all(|f| crate::commands::is_bvh(f)) {
        return usage("--steer takes BVH files of one rig (walks, runs, turns)".to_string());
    }
    let v = Viewer::start(a.files, &viewer_options(a.serve, load, a.steer))?;
    match a.screenshot {
        Some(out) => {
            let loaded = v.wait_loaded();
            let failed = report(&loaded);
            if failed == loaded.len() {
                return Ok(1);
            }
            v.screenshot(out, a.time, size, method_name(a.method))?;
            eprintln!(
                "wrote {} ({}x{}, t = {} s)",
                out.display(),
                size.0,
                size.1,
                a.time
            );
            Ok(if failed > 0 { 1 } else { 0 })
        }
        None => {
            announce(&v, a.serve, a.method)?;
            serve(v)
        }
    }
}

/// The walker of `osteon example walker` in a generated body, rigged by bone heat.
pub fn demo(dir: &Path, no_serve: bool, s: &ServeArgs) -> Result<u8> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let t = std::time::Instant::now();
    let clip = osteon::builtin::walker();
    let skeleton = clip.skeleton().clone();
    let (mesh, weights, _) =
        osteon::rig::rigged_body(&skeleton, &Default::default(), &Default::default())?;
    let glb = dir.join("demo.glb");
    write_gltf(
        &glb,
        &GltfOutput {
            skeleton: &skeleton,
            mesh: Some((&mesh, &weights)),
            inverse_bind: None,
            clips: &[("walk", &clip)],
            root_transform: osteon::glam::Mat4::IDENTITY,
            look: None,
        },
    )?;
    eprintln!(
        "wrote {}: the walker ({} joints) in a body of {} vertices rigged by bone heat, in {:.2} s",
        glb.display(),
        skeleton.len(),
        mesh.num_vertices(),
        t.elapsed().as_secs_f64()
    );
    let v = Viewer::start(
        std::slice::from_ref(&glb),
        &viewer_options(s, LoadOptions::default(), false),
    )?;
    if !no_serve {
        announce(&v, s, ViewMethod::Lbs)?;
    }
    if report(&v.wait_loaded()) > 0 {
        return Ok(1);
    }
    let png = dir.join("demo.png");
    if browser::find_chromium().is_some() {
        v.screenshot(&png, 0.5, (1280, 720), "lbs")?;
        eprintln!("wrote {}", png.display());
    } else {
        eprintln!("no Chromium installed: no screenshot (install chromium for demo.png)");
    }
    if no_serve {
        return Ok(0);
    }
    v.serve_until_ctrl_c();
    Ok(0)
}
