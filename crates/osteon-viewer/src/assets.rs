//! The web app, embedded in the binary so that `osteon` is self-contained: the files of
//! `viewer/` and the pinned three.js of `viewer/node_modules` (see build.rs).

pub struct Asset {
    pub path: &'static str,
    pub mime: &'static str,
    pub bytes: &'static [u8],
}

macro_rules! asset {
    ($path:literal, $mime:expr, $file:literal) => {
        Asset {
            path: $path,
            mime: $mime,
            bytes: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../viewer/", $file)),
        }
    };
}

const JS: &str = "text/javascript; charset=utf-8";

pub static ASSETS: &[Asset] = &[
    asset!("/", "text/html; charset=utf-8", "index.html"),
    asset!("/style.css", "text/css; charset=utf-8", "src/style.css"),
    asset!("/api.js", JS, "src/api.js"),
    asset!("/main.js", JS, "src/main.js"),
    asset!("/skinning.js", JS, "src/skinning.js"),
    asset!("/skeleton.js", JS, "src/skeleton.js"),
    asset!("/panel.js", JS, "src/panel.js"),
    asset!("/readback.js", JS, "src/readback.js"),
    asset!("/stage.js", JS, "src/stage.js"),
    asset!("/posing.js", JS, "src/posing.js"),
    asset!("/steering.js", JS, "src/steering.js"),
    asset!("/gizmo.js", JS, "src/gizmo.js"),
    asset!("/volumes.js", JS, "src/volumes.js"),
    asset!("/favicon.svg", "image/svg+xml", "src/favicon.svg"),
    asset!(
        "/vendor/three.module.min.js",
        JS,
        "node_modules/three/build/three.module.min.js"
    ),
    asset!(
        "/vendor/OrbitControls.js",
        JS,
        "node_modules/three/examples/jsm/controls/OrbitControls.js"
    ),
    asset!(
        "/vendor/TransformControls.js",
        JS,
        "node_modules/three/examples/jsm/controls/TransformControls.js"
    ),
];

/// The asset at exactly this path (no normalisation: anything else is not ours).
pub fn find(path: &str) -> Option<&'static Asset> {
    let path = if path == "/index.html" { "/" } else { path };
    ASSETS.iter().find(|a| a.path == path)
}
