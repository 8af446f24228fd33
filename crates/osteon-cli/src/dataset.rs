//! `osteon dataset`: a corpus of capture files to a Zarr store with a Parquet
//! manifest, on this machine's cores (`--scheduler threads`), or through the Python
//! module's Dask orchestration (`processes`: a local cluster; an address: a running
//! scheduler).

use crate::commands::{options, usage, Result};
use crate::ReadArgs;
use osteon::dataset::manifest::Status;
use osteon::dataset::{self, Options};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub struct DatasetArgs<'a> {
    pub inputs: &'a [PathBuf],
    pub output: &'a Path,
    pub fps: Option<f64>,
    pub features: Option<&'a str>,
    pub window: Option<usize>,
    pub stride: Option<usize>,
    pub scale: Option<f64>,
    pub units: Option<&'a str>,
    pub chunk_frames: usize,
    pub scheduler: &'a str,
    pub quiet: bool,
}

/// The options the flags ask for.
fn dataset_options(a: &DatasetArgs<'_>, r: &ReadArgs) -> Result<Options> {
    Options::from_flags(
        a.features,
        a.fps,
        a.scale,
        a.units,
        a.window,
        a.stride,
        a.chunk_frames,
        options(r),
    )
    .or_else(|m| usage(format!("--{m}")))
}

pub fn dataset(a: &DatasetArgs<'_>, r: &ReadArgs) -> Result<u8> {
    let o = dataset_options(a, r)?;
    let files = dataset::inputs::expand(a.inputs).or_else(usage)?;
    if a.scheduler != "threads" {
        return on_dask(a, &o, &files);
    }
    let start = Instant::now();
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(files.len() as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} files {msg}")
            .expect("a valid template"),
    );
    let summary = dataset::build(&files, a.output, &o, &|p| {
        let secs = start.elapsed().as_secs_f64().max(1e-9);
        bar.set_position(p.files as u64);
        bar.set_message(format!(
            "{:.0} MB/s, {} failed",
            p.bytes as f64 / 1e6 / secs,
            p.failed
        ));
    })?;
    bar.finish_and_clear();
    report(a.output, &summary, start.elapsed().as_secs_f64())
}

/// The summary and the failures (from the manifest, where they are kept); exit 0 when
/// the store holds clips.
fn report(out: &Path, s: &dataset::Summary, secs: f64) -> Result<u8> {
    let rows = dataset::manifest::read(&out.join("manifest.parquet"))?;
    for r in rows.iter().filter(|r| r.status == Status::Failed) {
        match (r.line, r.column) {
            (Some(l), Some(c)) => {
                eprintln!("{}:{l}:{c}: {}", r.file, r.error.as_deref().unwrap_or(""))
            }
            _ => eprintln!("{}: {}", r.file, r.error.as_deref().unwrap_or("")),
        }
    }
    println!(
        "{}: {} file(s), {:.1} MB in {:.2} s ({:.0} MB/s): {} clip(s), {} frames in {} group(s); {} failed, {} skipped (repeated content), {} already stored",
        out.display(),
        s.files,
        s.bytes as f64 / 1e6,
        secs,
        s.bytes as f64 / 1e6 / secs.max(1e-9),
        s.clips,
        s.frames,
        s.groups,
        s.failed,
        s.skipped,
        s.known
    );
    let stored = rows.iter().any(|r| r.status == Status::Ok);
    Ok(if stored { 0 } else { 1 })
}

/// Hands the build to the Python module (Dask): the files and options as JSON on its
/// standard input.
fn on_dask(a: &DatasetArgs<'_>, o: &Options, files: &[PathBuf]) -> Result<u8> {
    let python = std::env::var("OSTEON_PYTHON").unwrap_or_else(|_| "python3".into());
    let job = serde_json::json!({
        "files": files.iter().map(|p| p.to_string_lossy()).collect::<Vec<_>>(),
        "output": a.output.to_string_lossy(),
        "options": o.to_json(),
        "scheduler": a.scheduler,
        "quiet": a.quiet,
    });
    let mut child = std::process::Command::new(&python)
        .args([
            "-c",
            "import sys, osteon.dataset as d; sys.exit(d._main_from_cli(sys.stdin.read()))",
        ])
        .stdin(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| {
            format!(
                "--scheduler {}: runs the Python module with Dask, but {python} could not start ({e}); set OSTEON_PYTHON to a Python that has osteon and distributed",
                a.scheduler
            )
        })?;
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin was piped");
        stdin.write_all(job.to_string().as_bytes())?;
    }
    let status = child.wait()?;
    Ok(status.code().unwrap_or(1).clamp(0, 255) as u8)
}
