//! `osteon graph` and `osteon synth`: a motion graph built from capture files and
//! saved as JSON, and a random walk through it written as BVH.

use crate::commands::{is_bvh, options, read, usage, Result};
use crate::ReadArgs;
use osteon::motion::{synth, GraphOptions, MotionGraph};
use osteon::Clip;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn read_clip(path: &Path, r: &ReadArgs) -> Result<Clip> {
    Ok(read(path, r)?.clip)
}

fn write_json(path: &Path, v: &Value) -> Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    osteon::io::atomic::write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

pub struct GraphArgs<'a> {
    pub inputs: &'a [PathBuf],
    pub fps: f64,
    pub window: usize,
    pub threshold: Option<f32>,
    pub metric: osteon::motion::distance::Metric,
    pub output: &'a Path,
    pub matrix: Option<&'a Path>,
}

pub fn graph(a: &GraphArgs<'_>, r: &ReadArgs) -> Result<u8> {
    if a.output.extension().and_then(|e| e.to_str()) != Some("json") {
        return usage(format!(
            "{}: graph writes JSON (-o graph.json)",
            a.output.display()
        ));
    }
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return usage(format!("--fps {}: expected a positive frame rate", a.fps));
    }
    let clips = a
        .inputs
        .iter()
        .map(|p| read_clip(p, r))
        .collect::<Result<Vec<_>>>()?;
    let o = GraphOptions {
        fps: Some(a.fps),
        window: a.window,
        metric: a.metric,
        threshold: a.threshold,
    };
    let clips = MotionGraph::prepare(&clips, &o).map_err(|e| match e {
        osteon::motion::MotionError::Skeleton(i) => format!(
            "{}: not the skeleton of {} (joint names and parents must agree)",
            a.inputs[i].display(),
            a.inputs[0].display()
        )
        .into(),
        e => Box::<dyn std::error::Error>::from(e.to_string()),
    })?;
    if let Some(p) = a.matrix {
        if p.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.eq_ignore_ascii_case("png"))
            != Some(true)
        {
            return usage(format!("--matrix {}: expected a .png file", p.display()));
        }
    }
    let t = std::time::Instant::now();
    let m = osteon::motion::DistanceMatrix::with_metric(&clips, o.window, o.metric)?;
    let g = MotionGraph::from_matrix(&clips, &m, o.threshold)?;
    let took = t.elapsed().as_secs_f64();
    if let Some(p) = a.matrix {
        let (side, rgb) = osteon::motion::picture::matrix_picture(&m, &g, 1024);
        let bytes = osteon::io::png::encode_rgb(side, side, &rgb);
        osteon::io::atomic::write_atomic(p, |w| w.write_all(&bytes))?;
        eprintln!(
            "wrote {} ({side} x {side}: light is close, red a transition)",
            p.display()
        );
    }
    let paths: Vec<String> = a
        .inputs
        .iter()
        .map(|p| {
            std::fs::canonicalize(p)
                .unwrap_or_else(|_| p.clone())
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let text = osteon::motion::file::to_json(&g, &paths, a.fps);
    osteon::io::atomic::write_atomic(a.output, |w| w.write_all(text.as_bytes()))?;
    let nodes = g.kept.iter().filter(|&&k| k).count();
    eprintln!(
        "{} frames at {} fps, window {}: threshold {:.4} (file units, root mean square{}), {} local minima below it, {} transitions in the largest strongly connected component ({} frames, {:.1} s); built in {:.3} s",
        g.kept.len(),
        a.fps,
        g.window,
        g.threshold,
        if a.threshold.is_some() { "" } else { "; the median of the local minima" },
        g.candidates,
        g.transitions.len(),
        nodes,
        nodes as f64 * g.frame_time,
        took
    );
    eprintln!("wrote {}", a.output.display());
    Ok(0)
}

/// The x,z points of a path CSV file (`#` comments, blank lines and a header line
/// allowed).
fn read_path_csv(path: &Path) -> Result<Vec<osteon::glam::Vec2>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split(',').collect();
        let numbers: Vec<Option<f32>> = fields.iter().map(|f| f.trim().parse().ok()).collect();
        if points.is_empty() && numbers.iter().all(|n| n.is_none()) {
            continue; // a header
        }
        if fields.len() != 2 {
            return Err(format!(
                "{}:{}:1: expected two values x,z, found {} ({t:?})",
                path.display(),
                i + 1,
                fields.len()
            )
            .into());
        }
        let mut column = 1;
        let mut xz = [0f32; 2];
        for (k, (f, n)) in fields.iter().zip(&numbers).enumerate() {
            match n.filter(|v| v.is_finite()) {
                Some(v) => xz[k] = v,
                None => {
                    return Err(format!(
                        "{}:{}:{column}: expected a number, found {:?}",
                        path.display(),
                        i + 1,
                        f.trim()
                    )
                    .into())
                }
            }
            column += f.len() + 1;
        }
        points.push(osteon::glam::Vec2::new(xz[0], xz[1]));
    }
    Ok(points)
}

pub struct SynthArgs<'a> {
    pub graph: &'a Path,
    pub seconds: Option<f64>,
    pub seed: u64,
    pub path: Option<&'a Path>,
    pub plant_feet: bool,
    pub output: &'a Path,
    pub report: Option<&'a Path>,
}

pub fn synth(a: &SynthArgs<'_>, r: &ReadArgs) -> Result<u8> {
    if !is_bvh(a.output) {
        return usage(format!(
            "{}: synth writes BVH (-o out.bvh)",
            a.output.display()
        ));
    }
    if let Some(s) = a
        .seconds
        .filter(|s| !(s.is_finite() && *s > 0.0 && *s <= 86_400.0))
    {
        return usage(format!("--seconds {s}: expected 0 to 86400"));
    }
    let floor_path = match a.path {
        Some(p) => Some(
            osteon::motion::path::FloorPath::new(&read_path_csv(p)?)
                .map_err(|e| format!("{}: {e}", p.display()))?,
        ),
        None => None,
    };
    let text =
        std::fs::read_to_string(a.graph).map_err(|e| format!("{}: {e}", a.graph.display()))?;
    let (g, clips) = match osteon::motion::file::from_json(&text, a.graph, &options(r)) {
        Err(osteon::motion::MotionError::File(m)) if m.contains("not a motion graph") => {
            return usage(m)
        }
        x => x?,
    };
    let (clip, report) = match &floor_path {
        Some(fp) => {
            let o = osteon::motion::path::PathOptions {
                max_seconds: a.seconds.unwrap_or(600.0),
                plant_feet: a.plant_feet,
                ..Default::default()
            };
            osteon::motion::path::follow(&g, &clips, fp, &o)?
        }
        None => synth::walk_with(
            &g,
            &clips,
            a.seconds.expect("clap requires it"),
            a.seed,
            a.plant_feet,
        )?,
    };
    osteon::io::bvh::write_bvh(a.output, &clip)?;
    if let Some(p) = a.report {
        let segments: Vec<Value> = report
            .segments
            .iter()
            .map(|s| json!({"source": s.source, "start": s.start, "end": s.end}))
            .collect();
        let transitions: Vec<Value> = report
            .transitions
            .iter()
            .map(|t| {
                json!({"from": {"source": t.from.0, "frame": t.from.1},
                       "to": {"source": t.to.0, "frame": t.to.1}, "frame": t.frame})
            })
            .collect();
        write_json(
            p,
            &json!({"segments": segments, "transitions": transitions}),
        )?;
    }
    eprintln!(
        "{} frames ({:.1} s): {} stretches of the sources, {} transitions; wrote {}",
        clip.num_frames(),
        clip.duration(),
        report.segments.len(),
        report.transitions.len(),
        a.output.display()
    );
    Ok(0)
}
