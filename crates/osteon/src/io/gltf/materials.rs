//! Materials, textures, samplers and images, kept as the file gave them: osteon draws
//! only the base colour, but what it writes back must look in Blender, three.js and
//! engines as what it read. The JSON of each material, texture and sampler is kept
//! as it is (its indices into the other arrays stay valid, since the arrays are kept
//! whole and in order); each image's bytes are kept, from a buffer view, a data URI
//! or a file beside the glTF, and written back embedded.

use super::accessor::{self, err, opt_usize, Result};
use serde_json::Value;
use std::path::Path;

/// One image: its bytes and media type (`image/png`, `image/jpeg` ...).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub name: Option<String>,
    pub mime: String,
    /// Empty when the file named an image file that was not found.
    pub bytes: Vec<u8>,
    /// The file name it was given by, kept for an image whose file was not found.
    pub uri: Option<String>,
}

/// What a file's meshes look like: every material, texture, sampler and image.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Materials {
    /// The `materials` array as read (JSON objects).
    pub materials: Vec<Value>,
    /// The `textures` array as read (`source` indexes `images`).
    pub textures: Vec<Value>,
    /// The `samplers` array as read.
    pub samplers: Vec<Value>,
    pub images: Vec<Image>,
    /// The `extensionsUsed` entries the materials and textures name, and which of
    /// them are required.
    pub extensions_used: Vec<String>,
    pub extensions_required: Vec<String>,
}

impl Materials {
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty() && self.textures.is_empty() && self.images.is_empty()
    }

    /// The image holding material `m`'s base colour texture, if it has one.
    pub fn base_color_image(&self, m: usize) -> Option<&Image> {
        let tex = self
            .materials
            .get(m)?
            .pointer("/pbrMetallicRoughness/baseColorTexture/index")?
            .as_u64()? as usize;
        let source = self.textures.get(tex)?.get("source")?.as_u64()? as usize;
        self.images.get(source)
    }

    /// Material `m`'s base colour factor (RGBA), white when it gives none.
    pub fn base_color_factor(&self, m: usize) -> [f32; 4] {
        let f = self
            .materials
            .get(m)
            .and_then(|v| v.pointer("/pbrMetallicRoughness/baseColorFactor"))
            .and_then(Value::as_array);
        match f {
            Some(a) if a.len() == 4 => {
                let c = |i: usize| a[i].as_f64().unwrap_or(1.0) as f32;
                [c(0), c(1), c(2), c(3)]
            }
            _ => [1.0; 4],
        }
    }
}

fn array(doc: &Value, key: &str) -> Vec<Value> {
    doc.get(key)
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default()
}

/// The media type of an image file by its name, for images given by a file name.
fn mime_of(uri: &str) -> String {
    let lower = uri.to_ascii_lowercase();
    let kind = if lower.ends_with(".png") {
        "png"
    } else if lower.ends_with(".jpg") || lower.ends_with(".jpeg") {
        "jpeg"
    } else if lower.ends_with(".webp") {
        "webp"
    } else if lower.ends_with(".ktx2") {
        return "image/ktx2".into();
    } else {
        "png"
    };
    format!("image/{kind}")
}

/// Reads the materials, textures, samplers and images of `doc`. An image file that
/// cannot be found is a warning (its texture then has no picture), not an error:
/// the meshes and clips are what osteon reads a file for.
pub(super) fn read_materials(
    doc: &Value,
    buffers: &[Vec<u8>],
    dir: Option<&Path>,
    warnings: &mut Vec<String>,
) -> Result<Materials> {
    let mut images = Vec::new();
    for (i, im) in array(doc, "images").iter().enumerate() {
        let at = format!("images[{i}]");
        let name = im.get("name").and_then(Value::as_str).map(str::to_string);
        let given_mime = im.get("mimeType").and_then(Value::as_str);
        let mut missing = None;
        let (mime, bytes) = if let Some(v) = opt_usize(im, &at, "bufferView")? {
            let (b, _) = accessor::view(doc, buffers, v, &format!("{at}.bufferView"))?;
            (given_mime.unwrap_or("image/png").to_string(), b.to_vec())
        } else if let Some(uri) = im.get("uri").and_then(Value::as_str) {
            if let Some(rest) = uri.strip_prefix("data:") {
                let Some((head, data)) = rest.split_once(',') else {
                    return err(format!("{at}.uri"), "a data URI without a comma");
                };
                let Some(mime) = head.strip_suffix(";base64") else {
                    return err(format!("{at}.uri"), "only base64 data URIs are supported");
                };
                use base64::Engine;
                let bytes = base64::engine::general_purpose::STANDARD
                    .decode(data)
                    .map_err(|e| accessor::JsonError {
                        at: format!("{at}.uri"),
                        message: format!("invalid base64: {e}"),
                    })?;
                (mime.to_string(), bytes)
            } else {
                let rel = super::read::percent_decode(uri);
                let p = dir.unwrap_or(Path::new(".")).join(&rel);
                let inside = !rel.contains("..") && !Path::new(&rel).is_absolute();
                match std::fs::read(&p) {
                    Ok(b) if inside => (given_mime.map_or_else(|| mime_of(uri), str::to_string), b),
                    _ => {
                        warnings.push(format!(
                            "{at}: image file {uri:?} not found beside the file: its textures have no picture"
                        ));
                        missing = Some(uri.to_string());
                        (mime_of(uri), Vec::new())
                    }
                }
            }
        } else {
            return err(at, "an image needs a uri or a bufferView");
        };
        images.push(Image {
            name,
            mime,
            bytes,
            uri: missing,
        });
    }
    let materials = array(doc, "materials");
    let textures = array(doc, "textures");
    // The extensions these name (KHR_texture_transform, KHR_materials_* ...).
    let text = serde_json::to_string(&(&materials, &textures)).unwrap_or_default();
    let named = |key: &str| -> Vec<String> {
        array(doc, key)
            .iter()
            .filter_map(Value::as_str)
            .filter(|e| text.contains(&format!("\"{e}\"")))
            .map(str::to_string)
            .collect()
    };
    Ok(Materials {
        extensions_used: named("extensionsUsed"),
        extensions_required: named("extensionsRequired"),
        materials,
        textures,
        samplers: array(doc, "samplers"),
        images,
    })
}
