//! Reading accessors out of buffers, with every size and offset checked. Errors name
//! the JSON path of what is wrong (`accessors[3].count`).

use serde_json::Value;

/// An error at a JSON path of the document.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonError {
    pub at: String,
    pub message: String,
}

pub type Result<T> = std::result::Result<T, JsonError>;

pub fn err<T>(at: impl Into<String>, message: impl Into<String>) -> Result<T> {
    Err(JsonError {
        at: at.into(),
        message: message.into(),
    })
}

/// Field `key` of `v` as an unsigned integer; `None` when absent.
pub fn opt_usize(v: &Value, at: &str, key: &str) -> Result<Option<usize>> {
    match v.get(key) {
        None => Ok(None),
        Some(x) => match x.as_u64() {
            Some(n) if n <= usize::MAX as u64 => Ok(Some(n as usize)),
            _ => err(
                format!("{at}.{key}"),
                format!("expected a non-negative integer, found {x}"),
            ),
        },
    }
}

pub fn req_usize(v: &Value, at: &str, key: &str) -> Result<usize> {
    opt_usize(v, at, key)?.map_or_else(
        || err(format!("{at}.{key}"), "required field is missing"),
        Ok,
    )
}

/// Element `i` of top-level array `name` (`accessors`, `bufferViews` ...).
pub fn item<'a>(doc: &'a Value, name: &str, i: usize, from: &str) -> Result<&'a Value> {
    let arr = doc.get(name).and_then(Value::as_array);
    match arr.and_then(|a| a.get(i)) {
        Some(v) => Ok(v),
        None => err(
            from,
            format!(
                "refers to {name}[{i}], but the file has {} {name}",
                arr.map_or(0, |a| a.len())
            ),
        ),
    }
}

/// Numbers of an `n`-float array field (`translation`, `matrix` ...), when present.
pub fn opt_floats(v: &Value, at: &str, key: &str, n: usize) -> Result<Option<Vec<f32>>> {
    let Some(x) = v.get(key) else { return Ok(None) };
    let arr = x.as_array().filter(|a| a.len() == n);
    let vals: Option<Vec<f32>> = arr.and_then(|a| {
        a.iter()
            .map(|e| e.as_f64().map(|f| f as f32))
            .collect::<Option<Vec<f32>>>()
    });
    match vals {
        Some(v) if v.iter().all(|f| f.is_finite()) => Ok(Some(v)),
        _ => err(
            format!("{at}.{key}"),
            format!("expected {n} finite numbers, found {x}"),
        ),
    }
}

/// The component types of glTF accessors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Component {
    I8,
    U8,
    I16,
    U16,
    U32,
    F32,
}

impl Component {
    fn from_code(c: u64) -> Option<Component> {
        Some(match c {
            5120 => Component::I8,
            5121 => Component::U8,
            5122 => Component::I16,
            5123 => Component::U16,
            5125 => Component::U32,
            5126 => Component::F32,
            _ => return None,
        })
    }

    pub fn size(self) -> usize {
        match self {
            Component::I8 | Component::U8 => 1,
            Component::I16 | Component::U16 => 2,
            Component::U32 | Component::F32 => 4,
        }
    }

    /// Reads one component as f64; normalised integers map to [0, 1] or [-1, 1].
    fn read(self, b: &[u8], normalized: bool) -> f64 {
        match self {
            Component::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Component::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Component::U8 => {
                let x = b[0] as f64;
                if normalized {
                    x / 255.0
                } else {
                    x
                }
            }
            Component::I8 => {
                let x = b[0] as i8 as f64;
                if normalized {
                    (x / 127.0).max(-1.0)
                } else {
                    x
                }
            }
            Component::U16 => {
                let x = u16::from_le_bytes([b[0], b[1]]) as f64;
                if normalized {
                    x / 65535.0
                } else {
                    x
                }
            }
            Component::I16 => {
                let x = i16::from_le_bytes([b[0], b[1]]) as f64;
                if normalized {
                    (x / 32767.0).max(-1.0)
                } else {
                    x
                }
            }
        }
    }
}

/// The decoded contents of an accessor: `count` elements of `width` components, as
/// f64 (exact for every glTF component type).
pub struct Data {
    pub width: usize,
    pub values: Vec<f64>,
}

impl Data {
    pub fn count(&self) -> usize {
        self.values.len() / self.width.max(1)
    }

    pub fn element(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }
}

fn width_of(t: &str) -> Option<usize> {
    Some(match t {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => return None,
    })
}

/// Reads accessor `index`, checking its type is one of `types` and its components
/// one of `components`.
pub fn read(
    doc: &Value,
    buffers: &[Vec<u8>],
    index: usize,
    from: &str,
    types: &[&str],
    components: &[Component],
) -> Result<Data> {
    let at = format!("accessors[{index}]");
    let acc = item(doc, "accessors", index, from)?;
    let count = req_usize(acc, &at, "count")?;
    let code = acc
        .get("componentType")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let component = Component::from_code(code).map_or_else(
        || {
            err(
                format!("{at}.componentType"),
                format!("expected a glTF component type, found {code}"),
            )
        },
        Ok,
    )?;
    if !components.contains(&component) {
        return err(
            format!("{at}.componentType"),
            format!("{component:?} is not allowed for {from} (expected one of {components:?})"),
        );
    }
    let ty = acc.get("type").and_then(Value::as_str).unwrap_or("");
    let width = width_of(ty).map_or_else(
        || {
            err(
                format!("{at}.type"),
                format!("expected SCALAR, VEC2 ... MAT4, found {ty:?}"),
            )
        },
        Ok,
    )?;
    if !types.contains(&ty) {
        return err(
            format!("{at}.type"),
            format!("{ty} is not allowed for {from} (expected {types:?})"),
        );
    }
    let normalized = acc
        .get("normalized")
        .and_then(Value::as_bool)
        .unwrap_or(false);
    let elem = width * component.size();
    // Refuse counts that no buffer could hold before allocating for them.
    let limit = buffers.iter().map(Vec::len).sum::<usize>() + (1 << 20);
    if count.saturating_mul(width) > limit.saturating_mul(8) {
        return err(
            format!("{at}.count"),
            format!("{count} elements cannot fit in the file's buffers"),
        );
    }
    let mut values = vec![0.0f64; count * width];
    if let Some(view_index) = opt_usize(acc, &at, "bufferView")? {
        let (bytes, stride) = view(doc, buffers, view_index, &format!("{at}.bufferView"))?;
        let stride = stride.unwrap_or(elem);
        if stride < elem {
            return err(
                format!("bufferViews[{view_index}].byteStride"),
                format!("{stride} is smaller than an element ({elem} bytes)"),
            );
        }
        let offset = opt_usize(acc, &at, "byteOffset")?.unwrap_or(0);
        let needed = if count == 0 {
            0
        } else {
            offset + stride * (count - 1) + elem
        };
        if needed > bytes.len() {
            return err(format!("{at}.count"), format!("{count} elements from byte {offset} need {needed} bytes, bufferViews[{view_index}] has {}", bytes.len()));
        }
        for i in 0..count {
            let base = offset + i * stride;
            for c in 0..width {
                let p = base + c * component.size();
                values[i * width + c] = component.read(&bytes[p..p + component.size()], normalized);
            }
        }
    }
    if let Some(sparse) = acc.get("sparse") {
        let sat = format!("{at}.sparse");
        let n = req_usize(sparse, &sat, "count")?;
        let idx = sparse.get("indices").map_or_else(
            || err(format!("{sat}.indices"), "required field is missing"),
            Ok,
        )?;
        let val = sparse.get("values").map_or_else(
            || err(format!("{sat}.values"), "required field is missing"),
            Ok,
        )?;
        let icode = idx
            .get("componentType")
            .and_then(Value::as_u64)
            .unwrap_or(0);
        let icomp = Component::from_code(icode)
            .filter(|c| matches!(c, Component::U8 | Component::U16 | Component::U32));
        let icomp = icomp.map_or_else(
            || {
                err(
                    format!("{sat}.indices.componentType"),
                    format!("expected an unsigned integer type, found {icode}"),
                )
            },
            Ok,
        )?;
        let (ib, _) = view(
            doc,
            buffers,
            req_usize(idx, &format!("{sat}.indices"), "bufferView")?,
            &format!("{sat}.indices.bufferView"),
        )?;
        let (vb, _) = view(
            doc,
            buffers,
            req_usize(val, &format!("{sat}.values"), "bufferView")?,
            &format!("{sat}.values.bufferView"),
        )?;
        let io = opt_usize(idx, &format!("{sat}.indices"), "byteOffset")?.unwrap_or(0);
        let vo = opt_usize(val, &format!("{sat}.values"), "byteOffset")?.unwrap_or(0);
        let fits = |o: usize, size: usize, len: usize| {
            n.checked_mul(size)
                .and_then(|x| x.checked_add(o))
                .is_some_and(|end| end <= len)
        };
        if !fits(io, icomp.size(), ib.len()) || !fits(vo, elem, vb.len()) {
            return err(
                format!("{sat}.count"),
                format!("{n} sparse elements run past their buffer views"),
            );
        }
        for k in 0..n {
            let target = icomp.read(&ib[io + k * icomp.size()..], false) as usize;
            if target >= count {
                return err(
                    format!("{sat}.indices"),
                    format!("index {target} is past the accessor's {count} elements"),
                );
            }
            for c in 0..width {
                let p = vo + k * elem + c * component.size();
                values[target * width + c] =
                    component.read(&vb[p..p + component.size()], normalized);
            }
        }
    }
    if component == Component::F32 {
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return err(
                &at,
                format!(
                    "element {} holds {}, not a finite number",
                    k / width,
                    values[k]
                ),
            );
        }
    }
    Ok(Data { width, values })
}

/// The bytes of buffer view `index` and its stride.
pub fn view<'a>(
    doc: &Value,
    buffers: &'a [Vec<u8>],
    index: usize,
    from: &str,
) -> Result<(&'a [u8], Option<usize>)> {
    let at = format!("bufferViews[{index}]");
    let v = item(doc, "bufferViews", index, from)?;
    let b = req_usize(v, &at, "buffer")?;
    let buf = buffers.get(b).map_or_else(
        || {
            err(
                format!("{at}.buffer"),
                format!(
                    "refers to buffers[{b}], but the file has {} buffers",
                    buffers.len()
                ),
            )
        },
        Ok,
    )?;
    let offset = opt_usize(v, &at, "byteOffset")?.unwrap_or(0);
    let len = req_usize(v, &at, "byteLength")?;
    if offset.checked_add(len).is_none_or(|end| end > buf.len()) {
        return err(
            format!("{at}.byteLength"),
            format!(
                "bytes {offset} to {} run past the end of buffers[{b}] ({} bytes)",
                offset.saturating_add(len),
                buf.len()
            ),
        );
    }
    Ok((&buf[offset..offset + len], opt_usize(v, &at, "byteStride")?))
}
