//! A motion graph saved as JSON (`osteon graph` writes it; `osteon synth` and the
//! viewer read it): the source files (absolute paths and frame counts), the frame
//! rate and window, the threshold, the kept frames as stretches of each source, and
//! each transition with its distance and floor alignment. Reading it reads the
//! sources again and refuses them when they changed.

use super::{FloorAlign, GraphOptions, MotionError, MotionGraph, Transition};
use crate::clip::Clip;
use crate::io::bvh::ReadOptions;
use serde_json::{json, Value};
use std::path::Path;

/// The graph as JSON text; `paths` are the sources' paths, one a clip.
pub fn to_json(graph: &MotionGraph, paths: &[String], fps: f64) -> String {
    let at = |f: usize| {
        let (c, k) = graph.locate(f);
        json!({"source": c, "frame": k})
    };
    let mut kept = Vec::new();
    let mut f = 0;
    while f < graph.kept.len() {
        if graph.kept[f] {
            let (c, s) = graph.locate(f);
            while f + 1 < graph.kept.len() && graph.kept[f + 1] && graph.locate(f + 1).0 == c {
                f += 1;
            }
            kept.push(json!({"source": c, "start": s, "end": graph.locate(f).1}));
        }
        f += 1;
    }
    let sources: Vec<Value> = paths
        .iter()
        .enumerate()
        .map(|(c, p)| json!({"path": p, "frames": graph.starts[c + 1] - graph.starts[c]}))
        .collect();
    let transitions: Vec<Value> = graph
        .transitions
        .iter()
        .map(|t| {
            json!({"from": at(t.from), "to": at(t.to), "distance": t.distance,
                   "align": {"angle": t.align.angle, "x": t.align.x, "z": t.align.z}})
        })
        .collect();
    serde_json::to_string_pretty(&json!({
        "osteon": "motion graph", "version": 1, "fps": fps, "window": graph.window,
        "threshold": graph.threshold, "sources": sources, "kept": kept,
        "transitions": transitions,
    }))
    .expect("JSON of numbers and strings")
}

/// The graph in `text` (read from `file`, named in errors), its sources read with
/// `options` and prepared as when it was built.
pub fn from_json(
    text: &str,
    file: &Path,
    options: &ReadOptions,
) -> Result<(MotionGraph, Vec<Clip>), MotionError> {
    let bad = |what: String| MotionError::File(format!("{}: {what}", file.display()));
    let v: Value = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    if v["osteon"] != "motion graph" {
        return Err(bad("not a motion graph written by osteon graph".into()));
    }
    let num = |x: &Value, what: &str| x.as_f64().ok_or_else(|| bad(format!("no {what}")));
    let fps = num(&v["fps"], "fps")?;
    let window = num(&v["window"], "window")? as usize;
    let sources = v["sources"]
        .as_array()
        .ok_or_else(|| bad("no sources".into()))?;
    let mut clips = Vec::new();
    for s in sources {
        let p = Path::new(s["path"].as_str().unwrap_or_default());
        let bvh = crate::io::bvh::read_bvh_with(p, options)
            .map_err(|e| bad(format!("its source {e}")))?;
        clips.push(bvh.clip);
    }
    let o = GraphOptions {
        fps: Some(fps),
        window,
        ..GraphOptions::default()
    };
    let clips = MotionGraph::prepare(&clips, &o)?;
    let mut starts = vec![0usize];
    for (c, s) in clips.iter().zip(sources) {
        if s["frames"].as_u64() != Some(c.num_frames() as u64) {
            return Err(bad(format!(
                "{} has changed since the graph was built ({} frames, the graph says {})",
                s["path"],
                c.num_frames(),
                s["frames"]
            )));
        }
        starts.push(starts.last().unwrap() + c.num_frames());
    }
    let n = *starts.last().unwrap();
    let global = |c: &Value, f: &Value| -> Result<usize, MotionError> {
        match (c.as_u64(), f.as_u64()) {
            (Some(c), Some(f))
                if (c as usize) < clips.len() && (f as usize) < clips[c as usize].num_frames() =>
            {
                Ok(starts[c as usize] + f as usize)
            }
            _ => Err(bad(format!("a frame that is not in the sources: {c} {f}"))),
        }
    };
    let mut kept = vec![false; n];
    for k in v["kept"]
        .as_array()
        .ok_or_else(|| bad("no kept frames".into()))?
    {
        let (s, e) = (
            global(&k["source"], &k["start"])?,
            global(&k["source"], &k["end"])?,
        );
        if s > e {
            return Err(bad(format!("a stretch that ends before it starts: {k}")));
        }
        kept[s..=e].iter_mut().for_each(|x| *x = true);
    }
    let mut transitions = Vec::new();
    for t in v["transitions"]
        .as_array()
        .ok_or_else(|| bad("no transitions".into()))?
    {
        let al = &t["align"];
        transitions.push(Transition {
            from: global(&t["from"]["source"], &t["from"]["frame"])?,
            to: global(&t["to"]["source"], &t["to"]["frame"])?,
            distance: num(&t["distance"], "distance of a transition")? as f32,
            align: FloorAlign {
                angle: num(&al["angle"], "alignment of a transition")? as f32,
                x: num(&al["x"], "alignment of a transition")? as f32,
                z: num(&al["z"], "alignment of a transition")? as f32,
            },
        });
    }
    let g = MotionGraph {
        frame_time: clips[0].frame_time(),
        window,
        threshold: num(&v["threshold"], "threshold")? as f32,
        starts,
        candidates: transitions.len(),
        transitions,
        kept,
    };
    g.check().map_err(bad)?;
    Ok((g, clips))
}
