//! The HTTP side: routes, the guard every request passes, and the binary encodings the
//! page reads. Loopback only; only the embedded assets and the scenes it was given are
//! served; a foreign Host header (DNS rebinding) and any path that tries to climb
//! (`..`, `//`, `\`, their percent encodings) are refused before routing.

use crate::assets;
use crate::scene::{load_bytes, LoadOptions, Scene};
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, Path, Query, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use osteon::skin::Method;
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::{mpsc, Arc, Mutex, RwLock};

/// A scene slot: scenes load in the background, so the page can show the others.
pub enum Slot {
    Loading { name: String },
    Ready(Arc<Scene>),
    Failed { name: String, error: String },
}

pub struct AppState {
    pub slots: RwLock<Vec<Slot>>,
    pub load: LoadOptions,
    /// `Host` values accepted: 127.0.0.1, localhost and [::1] with the server's port.
    pub hosts: Vec<String>,
    /// Where a screenshot posted by the page goes, when one was asked for.
    pub screenshot: Mutex<Option<mpsc::Sender<Vec<u8>>>>,
    /// Meshes and clips encoded once, by (scene, clip or usize::MAX for the mesh): a
    /// page reload or a second page costs no copy.
    pub wire: Mutex<HashMap<(usize, usize), Bytes>>,
    /// Raised when a page has drawn its first frame (`POST /api/drawn`).
    pub drawn: Signal,
    /// Each scene's versions before its keys were set, newest last (`POST
    /// /api/scene/N/undo` takes one back).
    pub history: Mutex<HashMap<usize, Vec<Arc<Scene>>>>,
}

/// How long refining waits for a page to draw before it starts anyway.
const FIRST_FRAME_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// A flag raised once, that threads may wait for (with a limit).
#[derive(Default)]
pub struct Signal {
    raised: Mutex<bool>,
    changed: std::sync::Condvar,
}

impl Signal {
    pub fn raise(&self) {
        *self.raised.lock().expect("no panic holds the lock") = true;
        self.changed.notify_all();
    }

    /// Returns once the flag is up, or after `limit`.
    pub fn wait(&self, limit: std::time::Duration) {
        let up = self.raised.lock().expect("no panic holds the lock");
        let _ = self
            .changed
            .wait_timeout_while(up, limit, |up| !*up)
            .expect("no panic holds the lock");
    }
}

/// The calling thread (and the threads it starts) at nice 19. Linux keeps a nice
/// value per thread; elsewhere nothing changes.
fn lowest_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: plain system calls on the calling thread; a failure only leaves its
    // priority as it was.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, 19);
    }
}

/// The cache keys of a scene's mesh: one for its weights while refining, one after.
fn mesh_key(sc: &Scene) -> usize {
    usize::MAX - usize::from(sc.refining)
}

/// Replaces scene `id`, if it is refining, by its refined version (bone heat for a
/// generated body: a few tenths of a second, on the caller's thread). The page sees
/// `refining` in the scene's metadata, waits, and takes the mesh again.
///
/// It starts once a page has drawn its first frame (or after [`FIRST_FRAME_WAIT`]
/// without one), and runs at the lowest CPU priority on one thread, so that the page
/// never waits on it.
pub fn refine(state: &AppState, id: usize) {
    let sc = match state.slots.read().expect("no panic holds the lock").get(id) {
        Some(Slot::Ready(sc)) if sc.refining => sc.clone(),
        _ => return,
    };
    // Not while the page draws its first frame: in software WebGL that takes both
    // cores, and heat beside it slowed it by 0.1 s even at the lowest priority.
    state.drawn.wait(FIRST_FRAME_WAIT);
    lowest_priority();
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build();
    let solve = || match &one_thread {
        Ok(pool) => pool.install(|| sc.refined()),
        Err(_) => sc.refined(),
    };
    let refined =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(solve)).unwrap_or_else(|_| {
            let mut notes = sc.notes.clone();
            notes.push("bone heat failed unexpectedly: weights by distance".into());
            sc.settled(sc.weights.clone(), notes)
        });
    let wrinkled = refined.wrinkling.is_some();
    state.slots.write().expect("no panic holds the lock")[id] = Slot::Ready(Arc::new(refined));
    if wrinkled {
        // The wrinkles' amplitudes in the clips followed the new weights: the clips
        // encoded before are stale (the meshes are keyed by their weights).
        state
            .wire
            .lock()
            .expect("no panic holds the lock")
            .retain(|&(scene, key), _| scene != id || key >= usize::MAX - 1);
    }
}

/// The encoded bytes of `key`, made by `encode` the first time.
fn cached(s: &AppState, key: (usize, usize), encode: impl FnOnce() -> Vec<u8>) -> Response {
    if let Some(b) = s.wire.lock().expect("no panic holds the lock").get(&key) {
        return binary(b.clone());
    }
    let b = Bytes::from(encode());
    s.wire
        .lock()
        .expect("no panic holds the lock")
        .insert(key, b.clone());
    binary(b)
}

pub fn router(state: Arc<AppState>, max_upload: usize) -> Router {
    Router::new()
        .route("/api/scenes", get(scenes))
        .route("/api/scene/{id}", get(scene_meta))
        .route("/api/scene/{id}/mesh", get(mesh))
        .route("/api/scene/{id}/morph", get(morph))
        .route("/api/scene/{id}/centers", get(centers))
        .route("/api/scene/{id}/texture", get(texture))
        .route("/api/scene/{id}/clip/{clip}", get(clip))
        .route("/api/scene/{id}/clip/{clip}/joint/{joint}", get(joint))
        .route("/api/scene/{id}/clip/{clip}/skinned/{frame}", get(skinned))
        .route("/api/scene/{id}/clip/{clip}/pose", post(pose))
        .route("/api/scene/{id}/clip/{clip}/pick", post(pick))
        .route("/api/scene/{id}/clip/{clip}/springs/{frame}", get(springs))
        .route("/api/scene/{id}/clip/{clip}/volumes/{frame}", get(volumes))
        .route("/api/scene/{id}/clip/{clip}/key", post(key))
        .route("/api/scene/{id}/undo", post(undo_key))
        .route("/api/scene/{id}/steer", post(steer))
        .route("/api/scene/{id}/clip/{clip}/bvh", get(clip_bvh))
        .route("/api/scene/{id}/clip/{clip}/glb", get(clip_glb))
        .route(
            "/api/upload",
            post(upload).layer(DefaultBodyLimit::max(max_upload)),
        )
        .route("/api/drawn", post(drawn))
        .route(
            "/api/screenshot",
            post(screenshot).layer(DefaultBodyLimit::max(64 << 20)),
        )
        .fallback(asset)
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .with_state(state)
}

fn refuse(status: StatusCode, why: &str) -> Response {
    (status, format!("{why}\n")).into_response()
}

/// A path that names something above the served root, or that a file server might
/// read so: refused whatever the route.
pub fn climbs(path: &str) -> bool {
    let lower = path.to_ascii_lowercase();
    path.split('/').any(|s| s == "..")
        || path.contains("//")
        || path.contains('\\')
        || lower.contains("%2e")
        || lower.contains("%2f")
        || lower.contains("%5c")
        || lower.contains("%00")
}

async fn guard(State(s): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .map(str::to_ascii_lowercase);
    match host {
        None => return refuse(StatusCode::BAD_REQUEST, "a Host header is required"),
        Some(h) if !s.hosts.contains(&h) => {
            return refuse(
                StatusCode::FORBIDDEN,
                "foreign Host header: this server answers only to its loopback address",
            )
        }
        _ => {}
    }
    if climbs(req.uri().path()) {
        return refuse(StatusCode::BAD_REQUEST, "path outside the viewer");
    }
    let mut res = next.run(req).await;
    let h = res.headers_mut();
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    res
}

async fn asset(req: Request) -> Response {
    if req.method() != axum::http::Method::GET && req.method() != axum::http::Method::HEAD {
        return refuse(StatusCode::METHOD_NOT_ALLOWED, "only GET");
    }
    match assets::find(req.uri().path()) {
        Some(a) => ([(header::CONTENT_TYPE, a.mime)], a.bytes).into_response(),
        None => refuse(StatusCode::NOT_FOUND, "not found"),
    }
}

fn ready(s: &AppState, id: usize) -> Result<Arc<Scene>, Response> {
    let slots = s.slots.read().expect("no panic holds the lock");
    match slots.get(id) {
        Some(Slot::Ready(sc)) => Ok(sc.clone()),
        Some(Slot::Loading { .. }) => Err(refuse(StatusCode::SERVICE_UNAVAILABLE, "loading")),
        Some(Slot::Failed { error, .. }) => Err(refuse(StatusCode::UNPROCESSABLE_ENTITY, error)),
        None => Err(refuse(StatusCode::NOT_FOUND, "no such scene")),
    }
}

async fn scenes(State(s): State<Arc<AppState>>) -> Json<Value> {
    let slots = s.slots.read().expect("no panic holds the lock");
    let list: Vec<Value> = slots
        .iter()
        .enumerate()
        .map(|(id, slot)| match slot {
            Slot::Loading { name } => json!({"id": id, "name": name, "status": "loading"}),
            Slot::Ready(sc) => json!({"id": id, "name": sc.name, "status": "ready"}),
            Slot::Failed { name, error } => {
                json!({"id": id, "name": name, "status": "error", "error": error})
            }
        })
        .collect();
    Json(Value::Array(list))
}

fn meta(id: usize, sc: &Scene) -> Value {
    let sk = &sc.skeleton;
    let joints: Vec<Value> = (0..sk.len())
        .map(|j| {
            let axes: String = sc.euler_axes(j).iter().map(|a| a.letter()).collect();
            json!({
                "name": sk.name(j),
                "parent": sk.parents()[j],
                "endSite": sk.is_end_site(j),
                "axes": axes,
            })
        })
        .collect();
    let clips: Vec<Value> = sc
        .clips
        .iter()
        .map(|c| {
            json!({
                "name": c.name,
                "frames": c.clip.num_frames(),
                "frameTime": c.clip.frame_time(),
                "duration": c.clip.duration(),
                "texels": c.texels,
                "weights": !c.weights.is_empty(),
                "wrinkles": !c.amplitudes.is_empty(),
                "lattice": !c.control.is_empty(),
            })
        })
        .collect();
    let mesh = match (&sc.mesh, &sc.weights) {
        (Some(m), Some(w)) => json!({
            "vertices": m.num_vertices(),
            "triangles": m.num_triangles(),
            "influences": influences(w.k()),
            "uvs": m.uvs.len() == m.num_vertices(),
            "color": sc.look.as_ref().map(|l| l.factor),
            "texture": sc.look.as_ref().is_some_and(|l| l.texture.is_some()),
            "wrinkles": sc.wrinkling.as_ref().map_or(0, |w| w.wrinkles.len()),
            "lattice": sc.lattice.as_ref().map(|l| json!({
                "divisions": l.lattice.divisions,
                "min": l.lattice.min.to_array(),
                "max": l.lattice.max.to_array(),
            })),
            "morph": sc.morph.as_ref().map(|mo| json!({
                "targets": mo.targets.len(),
                "names": mo.names,
                "defaults": mo.defaults,
            })),
        }),
        _ => Value::Null,
    };
    let (lo, hi) = sc.bounds();
    json!({
        "id": id,
        "name": sc.name,
        "joints": joints,
        "clips": clips,
        "mesh": mesh,
        "bounds": {"min": lo.to_array(), "max": hi.to_array()},
        "notes": sc.notes,
        "refining": sc.refining,
        "steer": sc.steer.is_some(),
    })
}

/// Influences as the page's attributes hold them: 4 or 8.
fn influences(k: usize) -> usize {
    if k <= 4 {
        4
    } else {
        8
    }
}

async fn scene_meta(State(s): State<Arc<AppState>>, Path(id): Path<usize>) -> Response {
    match ready(&s, id) {
        Ok(sc) => Json(meta(id, &sc)).into_response(),
        Err(r) => r,
    }
}

fn binary(bytes: impl Into<Bytes>) -> Response {
    let bytes: Bytes = bytes.into();
    ([(header::CONTENT_TYPE, "application/octet-stream")], bytes).into_response()
}

fn push_f32(out: &mut Vec<u8>, v: impl IntoIterator<Item = f32>) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// positions (3V f32), normals (3V f32), joints (KV f32), weights (KV f32), indices
/// (3T u32), all little-endian, K = the meta's `influences`.
async fn mesh(State(s): State<Arc<AppState>>, Path(id): Path<usize>) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let (Some(m), Some(w)) = (&sc.mesh, &sc.weights) else {
        return refuse(StatusCode::NOT_FOUND, "no mesh");
    };
    let strongest = sc.wrinkling.as_ref().map(|w| w.strongest.as_slice());
    cached(&s, (id, mesh_key(&sc)), || encode_mesh(m, w, strongest))
}

/// The mesh's morph targets: every target's position deltas (3V f32 each), then
/// every target's normal deltas (3V f32 each; zeros where the file gives none).
async fn morph(State(s): State<Arc<AppState>>, Path(id): Path<usize>) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let (Some(mo), Some(m)) = (&sc.morph, &sc.mesh) else {
        return refuse(StatusCode::NOT_FOUND, "no morph targets");
    };
    let v = m.num_vertices();
    let mut out = Vec::with_capacity(mo.targets.len() * v * 24);
    for t in &mo.targets {
        push_f32(&mut out, t.positions.iter().flat_map(|p| p.to_array()));
    }
    for t in &mo.targets {
        if t.normals.len() == v {
            push_f32(&mut out, t.normals.iter().flat_map(|p| p.to_array()));
        } else {
            push_f32(&mut out, std::iter::repeat_n(0.0, 3 * v));
        }
    }
    binary(out)
}

/// Each vertex's centre of rotation, 3V f32 (computed on the first request, off the
/// server's own threads: a large mesh takes a second).
async fn centers(State(s): State<Arc<AppState>>, Path(id): Path<usize>) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let computed = tokio::task::spawn_blocking(move || {
        sc.prepared(Method::Cor).and_then(|p| p.centers()).map(|c| {
            let mut out = Vec::with_capacity(c.len() * 12);
            push_f32(&mut out, c.iter().flat_map(|p| p.to_array()));
            out
        })
    })
    .await;
    match computed {
        Ok(Some(out)) => binary(out),
        _ => refuse(StatusCode::NOT_FOUND, "no skinned mesh"),
    }
}

/// The base colour texture of a scene's mesh, as its file gave it (PNG, JPEG ...).
async fn texture(State(s): State<Arc<AppState>>, Path(id): Path<usize>) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    match sc.look.as_ref().and_then(|l| l.texture.as_ref()) {
        Some((mime, bytes)) => {
            let plain = mime
                .bytes()
                .all(|c| c.is_ascii_alphanumeric() || b"/+.-".contains(&c));
            let mime = if plain && mime.starts_with("image/") && mime.len() < 64 {
                mime.clone()
            } else {
                "application/octet-stream".into()
            };
            ([(header::CONTENT_TYPE, mime)], Bytes::from(bytes.clone())).into_response()
        }
        None => refuse(StatusCode::NOT_FOUND, "no texture"),
    }
}

/// positions, normals (3V f32), joints, weights (KV f32), indices (3T u32), then
/// texture coordinates (2V f32) when the mesh has them, then each vertex's strongest
/// wrinkle and weight (2V f32) when the scene has wrinkles.
fn encode_mesh(
    m: &osteon::Mesh,
    w: &osteon::skin::SkinWeights,
    wrinkles: Option<&[(u32, f32)]>,
) -> Vec<u8> {
    let v = m.num_vertices();
    let k = influences(w.k());
    let mut out = Vec::with_capacity(v * (24 + 8 * k) + m.indices.len() * 4);
    push_f32(&mut out, m.positions.iter().flat_map(|p| p.to_array()));
    push_f32(&mut out, m.normals.iter().flat_map(|p| p.to_array()));
    let pad = |vals: &[f32]| {
        let mut row = vec![0.0f32; k];
        row[..vals.len()].copy_from_slice(vals);
        row
    };
    let joints: Vec<f32> = w.joints().iter().map(|&j| j as f32).collect();
    push_f32(&mut out, joints.chunks_exact(w.k()).flat_map(pad));
    push_f32(&mut out, w.weights().chunks_exact(w.k()).flat_map(pad));
    for i in &m.indices {
        out.extend_from_slice(&i.to_le_bytes());
    }
    if m.uvs.len() == v {
        push_f32(&mut out, m.uvs.iter().flat_map(|t| t.to_array()));
    }
    if let Some(wr) = wrinkles {
        push_f32(&mut out, wr.iter().flat_map(|&(k, x)| [k as f32, x]));
    }
    out
}

#[derive(Deserialize)]
struct FramesQuery {
    /// The first frame of a range (with `count`): the page asks for frame 0 alone
    /// first, to draw before the whole clip has arrived.
    from: Option<usize>,
    count: Option<usize>,
}

/// World joint positions of every frame (3JF f32), then the palette of every frame
/// (4 texels J F f32), then the morph weights of every frame (T F f32, when the clip
/// has them), then the wrinkles' amplitudes (W F f32, when the scene has wrinkles),
/// then the lattice's control points (3C F f32, when it has one); of frames
/// `from..from + count` only, when asked.
async fn clip(
    State(s): State<Arc<AppState>>,
    Path((id, c)): Path<(usize, usize)>,
    Query(q): Query<FramesQuery>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let Some(clip) = sc.clips.get(c) else {
        return refuse(StatusCode::NOT_FOUND, "no such clip");
    };
    let frames = clip.clip.num_frames();
    let encode = |from: usize, count: usize| {
        let (p, t) = (clip.positions.len() / frames, clip.palette.len() / frames);
        let w = clip.weights.len() / frames;
        let a = clip.amplitudes.len() / frames;
        let l = clip.control.len() / frames;
        let mut out = Vec::with_capacity(count * (p + t + w + a + l) * 4);
        push_f32(
            &mut out,
            clip.positions[from * p..(from + count) * p].iter().copied(),
        );
        push_f32(
            &mut out,
            clip.palette[from * t..(from + count) * t].iter().copied(),
        );
        push_f32(
            &mut out,
            clip.weights[from * w..(from + count) * w].iter().copied(),
        );
        push_f32(
            &mut out,
            clip.amplitudes[from * a..(from + count) * a]
                .iter()
                .copied(),
        );
        push_f32(
            &mut out,
            clip.control[from * l..(from + count) * l].iter().copied(),
        );
        out
    };
    match (q.from, q.count) {
        (None, None) => cached(&s, (id, c), || encode(0, frames)),
        (Some(from), Some(count))
            if count > 0 && from.checked_add(count).is_some_and(|e| e <= frames) =>
        {
            binary(encode(from, count))
        }
        _ => refuse(
            StatusCode::BAD_REQUEST,
            &format!("frames: from and count within the clip's {frames} frames"),
        ),
    }
}

/// 26 f32 a frame: see [`Scene::joint_track`].
async fn joint(
    State(s): State<Arc<AppState>>,
    Path((id, c, j)): Path<(usize, usize, usize)>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    match sc.joint_track(c, j) {
        Some(t) => {
            let mut out = Vec::with_capacity(t.len() * 4);
            push_f32(&mut out, t);
            binary(out)
        }
        None => refuse(StatusCode::NOT_FOUND, "no such clip or joint"),
    }
}

#[derive(Deserialize)]
struct MethodQuery {
    method: Option<String>,
    /// 1: the wrinkles raised too.
    wrinkles: Option<u8>,
    /// 1: through the lattice instead.
    lattice: Option<u8>,
    /// 1: the normals too (3V f32 after the positions).
    normals: Option<u8>,
}

/// The mesh skinned by the core on the CPU (3V f32, then 3V normals with `normals=1`):
/// the reference for the GPU, and what the page draws for delta mush and direct delta
/// mush. Off the server's own threads: delta mush's first request prepares the mesh.
async fn skinned(
    State(s): State<Arc<AppState>>,
    Path((id, c, f)): Path<(usize, usize, usize)>,
    Query(q): Query<MethodQuery>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let method = match Method::from_name(q.method.as_deref().unwrap_or("lbs")) {
        Ok(m) => m,
        Err(why) => return refuse(StatusCode::BAD_REQUEST, &why),
    };
    let with_normals = q.normals == Some(1);
    let computed = tokio::task::spawn_blocking(move || {
        let (p, n) = if q.lattice == Some(1) {
            (sc.through_lattice(c, f)?, Vec::new())
        } else if q.wrinkles == Some(1) {
            (sc.wrinkled(c, f, method)?, Vec::new())
        } else {
            sc.skinned(c, f, method)?
        };
        if with_normals && n.len() != p.len() {
            return None;
        }
        let n = if with_normals { &n[..] } else { &[] };
        let mut out = Vec::with_capacity((p.len() + n.len()) * 12);
        push_f32(&mut out, p.iter().chain(n).flat_map(|p| p.to_array()));
        Some(out)
    })
    .await;
    match computed {
        Ok(Some(out)) => binary(out),
        _ => refuse(StatusCode::NOT_FOUND, "no such clip, frame or mesh"),
    }
}

#[derive(Deserialize)]
struct PickRequest {
    frame: usize,
    origin: [f32; 3],
    direction: [f32; 3],
}

/// The joint under a click: the ray (scene coordinates) against the posed bounding
/// volumes of the frame; `{"joint": null}` when it meets none.
async fn pick(
    State(s): State<Arc<AppState>>,
    Path((id, c)): Path<(usize, usize)>,
    Json(q): Json<PickRequest>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let found = tokio::task::spawn_blocking(move || {
        let hit = sc.pick(c, q.frame, q.origin.into(), q.direction.into())?;
        Some(match hit {
            Some((j, t)) => json!({"joint": j, "name": sc.skeleton.names()[j], "t": t}),
            None => json!({"joint": null}),
        })
    })
    .await;
    match found {
        Ok(Some(v)) => Json(v).into_response(),
        _ => refuse(
            StatusCode::NOT_FOUND,
            "no skinned mesh, clip or frame, or a ray of no direction",
        ),
    }
}

/// Skin on springs at a frame: each vertex's offset from its skinned position (3V
/// f32), the springs stepped through the clip up to it.
async fn springs(
    State(s): State<Arc<AppState>>,
    Path((id, c, f)): Path<(usize, usize, usize)>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    match tokio::task::spawn_blocking(move || sc.spring_offsets(c, f)).await {
        Ok(Some(p)) => {
            let mut out = Vec::with_capacity(p.len() * 12);
            push_f32(&mut out, p.iter().flat_map(|p| p.to_array()));
            binary(out)
        }
        _ => refuse(StatusCode::NOT_FOUND, "no skinned mesh, clip or frame"),
    }
}

/// The posed capsules of a frame, for drawing: `{"capsules": [[joint, ax, ay, az, bx,
/// by, bz, radius], ...]}` in scene coordinates.
async fn volumes(
    State(s): State<Arc<AppState>>,
    Path((id, c, f)): Path<(usize, usize, usize)>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let found = tokio::task::spawn_blocking(move || {
        let pal = sc.frame_palette(c, f)?;
        let caps = sc.bone_volumes()?.posed_capsules(&pal).ok()?;
        let rows: Vec<Value> = caps
            .iter()
            .map(|(j, k)| json!([j, k.a.x, k.a.y, k.a.z, k.b.x, k.b.y, k.b.z, k.radius]))
            .collect();
        Some(json!({ "capsules": rows }))
    })
    .await;
    match found {
        Ok(Some(v)) => Json(v).into_response(),
        _ => refuse(StatusCode::NOT_FOUND, "no skinned mesh, clip or frame"),
    }
}

#[derive(Deserialize)]
struct UploadQuery {
    name: Option<String>,
}

/// A file dropped on the page: read like a file given on the command line, added as a
/// new scene; an error comes back as `{"error": "file:line:column: ..."}`.
async fn upload(
    State(s): State<Arc<AppState>>,
    Query(q): Query<UploadQuery>,
    body: Bytes,
) -> Response {
    // Only the last component of the name is kept, and only to choose the reader and
    // to name the scene: nothing is ever written or read under it.
    let name: String = q
        .name
        .as_deref()
        .unwrap_or("upload")
        .rsplit(['/', '\\'])
        .next()
        .unwrap_or("upload")
        .chars()
        .filter(|c| !c.is_control())
        .take(200)
        .collect();
    let options = s.load.clone();
    let n = name.clone();
    let loaded = tokio::task::spawn_blocking(move || load_bytes(&n, &body, &options)).await;
    match loaded {
        Ok(Ok(scene)) => {
            let id = {
                let mut slots = s.slots.write().expect("no panic holds the lock");
                slots.push(Slot::Ready(Arc::new(scene)));
                slots.len() - 1
            };
            // A thread of its own: refining lowers its priority.
            let state = s.clone();
            std::thread::spawn(move || refine(&state, id));
            Json(json!({"id": id})).into_response()
        }
        Ok(Err(e)) => (StatusCode::UNPROCESSABLE_ENTITY, Json(json!({"error": e}))).into_response(),
        Err(_) => (
            StatusCode::INTERNAL_SERVER_ERROR,
            Json(json!({"error": format!("{name}: the reader failed unexpectedly")})),
        )
            .into_response(),
    }
}

/// The page has drawn its first frame: work held back for it (refining) may start.
async fn drawn(State(s): State<Arc<AppState>>) -> Response {
    s.drawn.raise();
    StatusCode::NO_CONTENT.into_response()
}

async fn screenshot(State(s): State<Arc<AppState>>, body: Bytes) -> Response {
    if !body.starts_with(b"\x89PNG\r\n\x1a\n") {
        return refuse(StatusCode::BAD_REQUEST, "a PNG image is expected");
    }
    let tx = s.screenshot.lock().expect("no panic holds the lock").take();
    match tx {
        Some(tx) => {
            let _ = tx.send(body.to_vec());
            StatusCode::NO_CONTENT.into_response()
        }
        None => refuse(StatusCode::NOT_FOUND, "no screenshot was asked for"),
    }
}

#[cfg(test)]
mod tests {
    use super::climbs;

    #[test]
    fn climbing_paths_are_recognised() {
        for p in [
            "/../Cargo.toml",
            "/a/../../etc/passwd",
            "//etc/passwd",
            "/%2e%2e/x",
            "/%2E%2E%2Fx",
            "/a\\..\\b",
            "/x%00.js",
        ] {
            assert!(climbs(p), "{p}");
        }
        for p in [
            "/",
            "/app.js",
            "/api/scene/0/clip/1",
            "/vendor/three.module.min.js",
        ] {
            assert!(!climbs(p), "{p}");
        }
    }
}

#[derive(Deserialize)]
struct Drag {
    joint: usize,
    at: [f32; 3],
}

#[derive(Deserialize)]
struct Turn {
    joint: usize,
    by: [f32; 4],
}

#[derive(Deserialize)]
struct PoseRequest {
    frame: usize,
    #[serde(default)]
    drags: Vec<Drag>,
    #[serde(default)]
    turns: Vec<Turn>,
    /// Local rotations (x, y, z, w a joint) of an edit in progress to start from.
    #[serde(default)]
    start: Option<Vec<[f32; 4]>>,
    #[serde(default)]
    pins: Vec<usize>,
    #[serde(default)]
    method: Option<String>,
}

/// A frame edited by turning joints and dragging them (forward and inverse kinematics
/// in the core): f32 local rotations (4J), joint positions (3J), palette (4 texels J).
async fn pose(
    State(s): State<Arc<AppState>>,
    Path((id, c)): Path<(usize, usize)>,
    Json(q): Json<PoseRequest>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let method = match q.method.as_deref().unwrap_or("fabrik") {
        "fabrik" => osteon::ik::Method::Fabrik,
        "ccd" => osteon::ik::Method::Ccd,
        "dls" => osteon::ik::Method::Dls,
        _ => return refuse(StatusCode::BAD_REQUEST, "method: fabrik, ccd or dls"),
    };
    let drags: Vec<(usize, osteon::glam::Vec3)> = q
        .drags
        .iter()
        .map(|d| (d.joint, osteon::glam::Vec3::from(d.at)))
        .collect();
    let turns: Vec<(usize, osteon::glam::Quat)> = q
        .turns
        .iter()
        .map(|t| (t.joint, osteon::glam::Quat::from_array(t.by)))
        .collect();
    let start: Option<Vec<osteon::glam::Quat>> = q.start.as_ref().map(|s| {
        s.iter()
            .map(|r| osteon::glam::Quat::from_array(*r))
            .collect()
    });
    let edit = crate::scene::Edit {
        start: start.as_deref(),
        turns: &turns,
        drags: &drags,
        pins: &q.pins,
        method,
    };
    match sc.posed(c, q.frame, &edit) {
        Ok(posed) => posed_bytes(&posed),
        Err(e) => refuse(StatusCode::UNPROCESSABLE_ENTITY, &e),
    }
}

#[derive(Deserialize)]
struct SteerRequest {
    /// A direction on the floor (x, z of the page's world), length up to 1.
    stick: [f32; 2],
    #[serde(default)]
    run: bool,
    /// Frames of 1/60 s to play.
    frames: usize,
}

/// The steered character `frames` frames on: rotations, positions and palette of the
/// last, as `pose` answers.
async fn steer(
    State(s): State<Arc<AppState>>,
    Path(id): Path<usize>,
    Json(q): Json<SteerRequest>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    match sc.steered(q.stick, q.run, q.frames) {
        Ok(posed) => posed_bytes(&posed),
        Err(e) => refuse(StatusCode::UNPROCESSABLE_ENTITY, &e),
    }
}

/// rotations (4J f32), positions (3J f32), palette, little-endian.
fn posed_bytes(p: &crate::scene::Posed) -> Response {
    let mut out =
        Vec::with_capacity((p.rotations.len() * 4 + p.positions.len() + p.palette.len()) * 4);
    push_f32(&mut out, p.rotations.iter().flat_map(|r| r.to_array()));
    push_f32(&mut out, p.positions.iter().copied());
    push_f32(&mut out, p.palette.iter().copied());
    binary(out)
}

#[derive(Deserialize)]
struct KeyRequest {
    frame: usize,
    rotations: Vec<[f32; 4]>,
    #[serde(default)]
    span: usize,
}

/// Sets a posed frame as a key of the clip, blended into `span` frames on each side;
/// the page then takes the clip again.
async fn key(
    State(s): State<Arc<AppState>>,
    Path((id, c)): Path<(usize, usize)>,
    Json(q): Json<KeyRequest>,
) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let rot: Vec<osteon::glam::Quat> = q
        .rotations
        .iter()
        .map(|r| osteon::glam::Quat::from_array(*r))
        .collect();
    match sc.keyed(c, q.frame, &rot, q.span.min(10_000)) {
        Ok(scene) => {
            s.history
                .lock()
                .expect("no panic holds the lock")
                .entry(id)
                .or_default()
                .push(sc.clone());
            s.slots.write().expect("no panic holds the lock")[id] = Slot::Ready(Arc::new(scene));
            s.wire
                .lock()
                .expect("no panic holds the lock")
                .remove(&(id, c));
            Json(json!({"ok": true})).into_response()
        }
        Err(e) => refuse(StatusCode::UNPROCESSABLE_ENTITY, &e),
    }
}

/// Takes back the last key set on scene `id` (its clips as they were before it); 409
/// when there is none.
async fn undo_key(State(s): State<Arc<AppState>>, Path(id): Path<usize>) -> Response {
    if let Err(r) = ready(&s, id) {
        return r;
    }
    let Some(before) = s
        .history
        .lock()
        .expect("no panic holds the lock")
        .get_mut(&id)
        .and_then(|h| h.pop())
    else {
        return refuse(StatusCode::CONFLICT, "no key to take back");
    };
    s.slots.write().expect("no panic holds the lock")[id] = Slot::Ready(before);
    s.wire
        .lock()
        .expect("no panic holds the lock")
        .retain(|&(scene, _), _| scene != id);
    Json(json!({"ok": true})).into_response()
}

/// The clip as BVH text, to download (edits included).
async fn clip_bvh(State(s): State<Arc<AppState>>, Path((id, c)): Path<(usize, usize)>) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    match sc.clip_bvh(c) {
        Some(text) => (
            [
                (
                    header::CONTENT_TYPE,
                    HeaderValue::from_static("text/plain; charset=utf-8"),
                ),
                (
                    header::CONTENT_DISPOSITION,
                    HeaderValue::from_static("attachment; filename=\"clip.bvh\""),
                ),
            ],
            Bytes::from(text),
        )
            .into_response(),
        None => refuse(StatusCode::NOT_FOUND, "no such clip"),
    }
}

/// The clip with the character as GLB, to download (edits included).
async fn clip_glb(State(s): State<Arc<AppState>>, Path((id, c)): Path<(usize, usize)>) -> Response {
    let sc = match ready(&s, id) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    match sc.clip_glb(c) {
        Some(bytes) => (
            [
                (
                    header::CONTENT_TYPE,
                    HeaderValue::from_static("model/gltf-binary"),
                ),
                (
                    header::CONTENT_DISPOSITION,
                    HeaderValue::from_static("attachment; filename=\"clip.glb\""),
                ),
            ],
            Bytes::from(bytes),
        )
            .into_response(),
        None => refuse(StatusCode::NOT_FOUND, "no such clip"),
    }
}
