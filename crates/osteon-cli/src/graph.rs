//! `osteon graph` and `osteon synth`: a motion graph built from capture files and
//! saved as JSON, and a random walk through it written as BVH.

use crate::commands::{options, usage, Result};
use crate::ReadArgs;
use osteon::motion::{synth, FloorAlign, GraphOptions, MotionGraph, Transition};
use osteon::Clip;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn read_clip(path: &Path, r: &ReadArgs) -> Result<Clip> {
    if path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.eq_ignore_ascii_case("bvh"))
        != Some(true)
    {
        return usage(format!("{}: expected a .bvh file", path.display()));
    }
    Ok(osteon::io::bvh::read_bvh_with(path, &options(r))?.clip)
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
    let m = osteon::motion::DistanceMatrix::new(&clips, o.window)?;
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
    let at = |f: usize| {
        let (c, k) = g.locate(f);
        json!({"source": c, "frame": k})
    };
    // The nodes kept, as stretches of each source.
    let mut kept = Vec::new();
    let mut f = 0;
    while f < g.kept.len() {
        if g.kept[f] {
            let s = f;
            let (c, _) = g.locate(f);
            while f + 1 < g.kept.len() && g.kept[f + 1] && g.locate(f + 1).0 == c {
                f += 1;
            }
            kept.push(json!({"source": c, "start": g.locate(s).1, "end": g.locate(f).1}));
        }
        f += 1;
    }
    let sources: Vec<Value> = a
        .inputs
        .iter()
        .zip(&clips)
        .map(|(p, c)| {
            let full = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
            json!({"path": full.to_string_lossy(), "frames": c.num_frames()})
        })
        .collect();
    let transitions: Vec<Value> = g
        .transitions
        .iter()
        .map(|t| {
            json!({"from": at(t.from), "to": at(t.to), "distance": t.distance,
                   "align": {"angle": t.align.angle, "x": t.align.x, "z": t.align.z}})
        })
        .collect();
    write_json(
        a.output,
        &json!({
            "osteon": "motion graph", "version": 1, "fps": a.fps, "window": g.window,
            "threshold": g.threshold, "sources": sources, "kept": kept,
            "transitions": transitions,
        }),
    )?;
    let nodes = g.kept.iter().filter(|&&k| k).count();
    eprintln!(
        "{} frames at {} fps, window {}: threshold {:.4} (file units, root mean square{}), {} local minima below it, {} transitions in the largest strongly connected component ({} frames, {:.1} s); built in {:.3} s",
        g.kept.len(),
        a.fps,
        g.window,
        g.threshold,
        if a.threshold.is_some() { "" } else { "; the lowest quarter of the local minima" },
        g.candidates,
        g.transitions.len(),
        nodes,
        nodes as f64 * g.frame_time,
        took
    );
    eprintln!("wrote {}", a.output.display());
    Ok(0)
}

/// The graph saved by [`graph`], with its clips read again and prepared as then.
fn load(path: &Path, r: &ReadArgs) -> Result<(MotionGraph, Vec<Clip>)> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if v["osteon"] != "motion graph" {
        return usage(format!(
            "{}: not a motion graph written by osteon graph",
            path.display()
        ));
    }
    let bad = |what: &str| format!("{}: {what}", path.display());
    let num = |x: &Value, what: &str| x.as_f64().ok_or_else(|| bad(what));
    let fps = num(&v["fps"], "no fps")?;
    let window = num(&v["window"], "no window")? as usize;
    let sources = v["sources"].as_array().ok_or_else(|| bad("no sources"))?;
    let clips = sources
        .iter()
        .map(|s| read_clip(Path::new(s["path"].as_str().unwrap_or_default()), r))
        .collect::<Result<Vec<_>>>()?;
    let o = GraphOptions {
        fps: Some(fps),
        window,
        threshold: None,
    };
    let clips = MotionGraph::prepare(&clips, &o)?;
    let mut starts = vec![0usize];
    for (c, s) in clips.iter().zip(sources) {
        if s["frames"].as_u64() != Some(c.num_frames() as u64) {
            return Err(bad(&format!(
                "{} has changed since the graph was built ({} frames, the graph says {})",
                s["path"],
                c.num_frames(),
                s["frames"]
            ))
            .into());
        }
        starts.push(starts.last().unwrap() + c.num_frames());
    }
    let n = *starts.last().unwrap();
    let global = |x: &Value| -> Result<usize> {
        let (c, f) = (x["source"].as_u64(), x["frame"].as_u64());
        match (c, f) {
            (Some(c), Some(f))
                if (c as usize) < clips.len() && (f as usize) < clips[c as usize].num_frames() =>
            {
                Ok(starts[c as usize] + f as usize)
            }
            _ => Err(bad(&format!("a frame that is not in the sources: {x}")).into()),
        }
    };
    let mut kept = vec![false; n];
    for k in v["kept"].as_array().ok_or_else(|| bad("no kept frames"))? {
        let (s, e) = (
            global(&json!({"source": k["source"], "frame": k["start"]}))?,
            global(&json!({"source": k["source"], "frame": k["end"]}))?,
        );
        kept[s..=e].iter_mut().for_each(|x| *x = true);
    }
    let mut transitions = Vec::new();
    for t in v["transitions"]
        .as_array()
        .ok_or_else(|| bad("no transitions"))?
    {
        let (from, to) = (global(&t["from"])?, global(&t["to"])?);
        let al = &t["align"];
        transitions.push(Transition {
            from,
            to,
            distance: num(&t["distance"], "a transition without distance")? as f32,
            align: FloorAlign {
                angle: num(&al["angle"], "a transition without alignment")? as f32,
                x: num(&al["x"], "a transition without alignment")? as f32,
                z: num(&al["z"], "a transition without alignment")? as f32,
            },
        });
    }
    let g = MotionGraph {
        frame_time: clips[0].frame_time(),
        window,
        threshold: num(&v["threshold"], "no threshold")? as f32,
        starts,
        candidates: transitions.len(),
        transitions,
        kept,
    };
    g.check().map_err(|e| bad(&e))?;
    Ok((g, clips))
}

pub struct SynthArgs<'a> {
    pub graph: &'a Path,
    pub seconds: f64,
    pub seed: u64,
    pub output: &'a Path,
    pub report: Option<&'a Path>,
}

pub fn synth(a: &SynthArgs<'_>, r: &ReadArgs) -> Result<u8> {
    if a.output
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.eq_ignore_ascii_case("bvh"))
        != Some(true)
    {
        return usage(format!(
            "{}: synth writes BVH (-o out.bvh)",
            a.output.display()
        ));
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 86_400.0) {
        return usage(format!("--seconds {}: expected 0 to 86400", a.seconds));
    }
    let (g, clips) = load(a.graph, r)?;
    let (clip, report) = synth::walk(&g, &clips, a.seconds, a.seed)?;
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
