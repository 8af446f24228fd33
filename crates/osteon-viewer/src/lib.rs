//! The osteon viewer: a local HTTP server (axum, loopback only) that turns files into
//! scenes with the core, and the browser app of `viewer/` that draws them.
//!
//! The core computes the animation: each clip's frames, forward kinematics and the
//! skinning palettes (as LBS matrices and as dual quaternions) are computed here and
//! sent as binary arrays; the page picks the frame for the time and skins on the GPU
//! with shaders that mirror the core's kernels (checked by the browser tests).
//!
//! ```no_run
//! let v = osteon_viewer::Viewer::start(&["walk.bvh".into()], &Default::default()).unwrap();
//! println!("{}", v.url());
//! v.serve_until_ctrl_c();
//! ```

mod assets;
pub mod browser;
pub mod scene;
mod server;

pub use scene::{LoadOptions, Scene, WeightMethod};

use server::{AppState, Slot};
use std::net::{Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct Options {
    /// The port on 127.0.0.1; 0 picks a free one.
    pub port: u16,
    /// The largest file the page may upload, in bytes.
    pub max_upload: usize,
    pub load: LoadOptions,
    /// All the files make one character steered by motion matching (WASD).
    pub steer: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            port: 0,
            max_upload: 256 << 20,
            load: LoadOptions::default(),
            steer: false,
        }
    }
}

/// A running viewer server.
pub struct Viewer {
    runtime: tokio::runtime::Runtime,
    addr: SocketAddr,
    state: Arc<AppState>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    /// Becomes true at Ctrl-C, from the moment the viewer starts: loading, a
    /// screenshot (whose Chromium is then killed) and serving all end on it.
    interrupted: tokio::sync::watch::Receiver<bool>,
}

/// How a scene's loading ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Loaded {
    Ready { name: String, notes: Vec<String> },
    Failed { name: String, error: String },
}

impl Viewer {
    /// Listens on 127.0.0.1 and starts loading `files` in the background (each becomes
    /// a scene, in order; a file that fails shows its error in the page).
    pub fn start(files: &[PathBuf], options: &Options) -> std::io::Result<Viewer> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind((
                Ipv4Addr::LOCALHOST,
                options.port,
            )))
            .map_err(|e| {
                std::io::Error::new(e.kind(), format!("127.0.0.1:{}: {e}", options.port))
            })?;
        let addr = listener.local_addr()?;
        let port = addr.port();
        // Steering: one scene made of all the files.
        let loads: Vec<Vec<PathBuf>> = if options.steer {
            vec![files.to_vec()]
        } else {
            files.iter().map(|f| vec![f.clone()]).collect()
        };
        let state = Arc::new(AppState {
            slots: RwLock::new(
                loads
                    .iter()
                    .map(|f| Slot::Loading {
                        name: display_name(&f[0]),
                    })
                    .collect(),
            ),
            load: options.load.clone(),
            hosts: ["127.0.0.1", "localhost", "[::1]"]
                .iter()
                .map(|h| format!("{h}:{port}"))
                .collect(),
            screenshot: Mutex::new(None),
            wire: Mutex::new(Default::default()),
            drawn: Default::default(),
            history: Default::default(),
        });
        for (i, f) in loads.into_iter().enumerate() {
            let (state, load, steer) = (state.clone(), options.load.clone(), options.steer);
            std::thread::spawn(move || {
                let name = display_name(&f[0]);
                let read = || {
                    if steer {
                        scene::steer_scene(&f, &load)
                    } else {
                        scene::load_path(&f[0], &load)
                    }
                };
                let slot = match std::panic::catch_unwind(read) {
                    Ok(Ok(sc)) => Slot::Ready(Arc::new(sc)),
                    Ok(Err(error)) => Slot::Failed { name, error },
                    Err(_) => Slot::Failed {
                        error: format!("{name}: the reader failed unexpectedly"),
                        name,
                    },
                };
                state.slots.write().expect("no panic holds the lock")[i] = slot;
                server::refine(&state, i);
            });
        }
        let (ctrl_c, interrupted) = tokio::sync::watch::channel(false);
        runtime.spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                let _ = ctrl_c.send(true);
            }
        });
        let app = server::router(state.clone(), options.max_upload);
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        runtime.spawn(async move {
            let _ = axum::serve(listener, app)
                .with_graceful_shutdown(async {
                    let _ = rx.await;
                })
                .await;
        });
        Ok(Viewer {
            runtime,
            addr,
            state,
            stop: Some(tx),
            interrupted,
        })
    }

    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    pub fn url(&self) -> String {
        format!("http://127.0.0.1:{}/", self.addr.port())
    }

    fn is_interrupted(&self) -> bool {
        *self.interrupted.borrow()
    }

    /// Waits until every file given to [`Viewer::start`] has loaded or failed (or
    /// Ctrl-C: the files still loading are then reported as failed).
    pub fn wait_loaded(&self) -> Vec<Loaded> {
        loop {
            {
                let slots = self.state.slots.read().expect("no panic holds the lock");
                let stop = self.is_interrupted();
                // (Not for refining: that waits for a page to draw.)
                if stop || !slots.iter().any(|s| matches!(s, Slot::Loading { .. })) {
                    return slots
                        .iter()
                        .map(|s| match s {
                            Slot::Ready(sc) => Loaded::Ready {
                                name: sc.name.clone(),
                                notes: sc.notes.clone(),
                            },
                            Slot::Failed { name, error } => Loaded::Failed {
                                name: name.clone(),
                                error: error.clone(),
                            },
                            Slot::Loading { name } => Loaded::Failed {
                                name: name.clone(),
                                error: format!("{name}: interrupted while loading"),
                            },
                        })
                        .collect();
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// A screenshot's time must be a time of the longest clip shown, as `osteon fk` and
    /// `osteon skin` ask of theirs (scenes without clips take any time).
    fn check_time(&self, time: f64) -> Result<(), String> {
        let slots = self.state.slots.read().expect("no panic holds the lock");
        let longest = slots
            .iter()
            .filter_map(|s| match s {
                Slot::Ready(sc) => sc
                    .clips
                    .iter()
                    .max_by(|a, b| a.clip.duration().total_cmp(&b.clip.duration())),
                _ => None,
            })
            .max_by(|a, b| a.clip.duration().total_cmp(&b.clip.duration()));
        match longest {
            Some(c) => c.clip.check_time(time).map_err(|e| format!("--time: {e}")),
            None if time.is_finite() && time >= 0.0 => Ok(()),
            None => Err(format!("--time must be a time in seconds, found {time}")),
        }
    }

    /// Renders the page in headless Chromium at `time` seconds and writes the picture
    /// to `out` (PNG, through a temporary file).
    /// `method` is the skinning shown: `lbs`, `dqs`, `cor`, `delta-mush`,
    /// `direct-delta-mush` or `side`.
    pub fn screenshot(
        &self,
        out: &Path,
        time: f64,
        size: (u32, u32),
        method: &str,
    ) -> Result<(), String> {
        self.check_time(time)?;
        let chromium = browser::find_chromium().ok_or(
            "no Chromium found for the screenshot: install chromium (or set OSTEON_CHROMIUM to a Chrome or Chromium)",
        )?;
        let (tx, rx) = mpsc::channel();
        *self
            .state
            .screenshot
            .lock()
            .expect("no panic holds the lock") = Some(tx);
        let profile = std::env::temp_dir().join(format!(
            "osteon-chromium-{}-{}",
            std::process::id(),
            self.addr.port()
        ));
        let url = format!(
            "{}?screenshot=1&time={time}&method={method}&width={}&height={}",
            self.url(),
            size.0,
            size.1
        );
        // The window a little larger than the picture, so that the page has it all.
        let window = (size.0 + 64, size.1 + 160);
        let mut child = browser::headless(&chromium, &url, window, &profile)
            .map_err(|e| format!("{}: {e}", chromium.display()))?;
        let started = Instant::now();
        // The page posts its picture; a Chromium that dies or hangs is an error.
        let png = loop {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(png) => break Ok(png),
                Err(_) => {
                    if self.is_interrupted() {
                        break Err("interrupted".to_string());
                    }
                    if let Ok(Some(status)) = child.try_wait() {
                        break Err(format!(
                            "{} exited ({status}) before rendering the page",
                            chromium.display()
                        ));
                    }
                    if started.elapsed() > Duration::from_secs(90) {
                        break Err(format!(
                            "{} did not render the page in 90 s",
                            chromium.display()
                        ));
                    }
                }
            }
        };
        let _ = child.kill();
        let _ = child.wait();
        let _ = std::fs::remove_dir_all(&profile);
        let png = png?;
        osteon::io::atomic::write_atomic(out, |w| w.write_all(&png)).map_err(|e| e.to_string())
    }

    /// Serves until Ctrl-C.
    pub fn serve_until_ctrl_c(mut self) {
        let mut interrupted = self.interrupted.clone();
        self.runtime.block_on(async {
            let _ = interrupted.wait_for(|&stop| stop).await;
        });
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}

fn display_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
