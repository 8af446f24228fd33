//! Between numpy and the core: array arguments checked and converted, arrays
//! handed back, errors as Python exceptions, read options.

use crate::*;

pyo3::create_exception!(
    osteon,
    ParseError,
    PyValueError,
    "A file could not be read. Attributes: file (str or None), line, column (from 1), message."
);

/// Frames per chunk of a long batch: between chunks the interpreter gets a chance to
/// deliver Ctrl-C (KeyboardInterrupt).
/// Large enough that a whole clip of a few minutes is one chunk (split over the cores
/// in the core), small enough that Ctrl-C waits a few milliseconds at most.
pub(crate) const CHUNK: usize = 16384;

pub(crate) fn parse_error(py: Python<'_>, e: &osteon::io::ParseError) -> PyErr {
    let err = ParseError::new_err(e.to_string());
    let v = err.value(py);
    let file = e.file.as_ref().map(|p| p.to_string_lossy().into_owned());
    let _ = v.setattr("file", file);
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("column", e.column);
    let _ = v.setattr("message", e.message.clone());
    err
}

pub(crate) fn io_error(py: Python<'_>, e: osteon::io::Error) -> PyErr {
    match e {
        osteon::io::Error::Parse(p) => parse_error(py, &p),
        osteon::io::Error::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(format!("{}: {source}", path.display()))
        }
        e @ osteon::io::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    }
}

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub(crate) fn read_options(positions: &str, strict: bool, lenient: bool) -> PyResult<ReadOptions> {
    let positions = match positions {
        "replace" => PositionMode::Replace,
        "add" => PositionMode::Add,
        other => {
            return Err(PyValueError::new_err(format!(
                "positions must be 'replace' or 'add', got {other:?}"
            )))
        }
    };
    if strict && lenient {
        return Err(PyValueError::new_err(
            "strict and lenient exclude each other",
        ));
    }
    let base = if strict {
        ReadOptions::strict()
    } else if lenient {
        ReadOptions::lenient()
    } else {
        ReadOptions::default()
    };
    Ok(ReadOptions { positions, ..base })
}

pub(crate) fn wrap(looped: bool) -> Wrap {
    if looped {
        Wrap::Loop
    } else {
        Wrap::Clamp
    }
}

/// Converts to the requested dtype when one is given (the core computes float32).
pub(crate) fn with_dtype<'py>(
    arr: Bound<'py, PyAny>,
    dtype: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    match dtype {
        None => Ok(arr),
        Some(d) => arr.call_method1("astype", (d,)),
    }
}

/// A float array argument as a flat f32 vector, after checking its shape against
/// `tail` (the trailing dimensions; `None` for "any"). Float64 input is converted.
pub(crate) fn float_array(
    obj: &Bound<'_, PyAny>,
    name: &str,
    expected: &str,
    ndim: usize,
    tail: &[usize],
) -> PyResult<(Vec<f32>, Vec<usize>)> {
    let (data, shape): (Vec<f32>, Vec<usize>) =
        if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f32>>() {
            (a.as_array().iter().copied().collect(), a.shape().to_vec())
        } else if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
            (
                a.as_array().iter().map(|&v| v as f32).collect(),
                a.shape().to_vec(),
            )
        } else {
            let kind = match obj.getattr("dtype") {
                Ok(d) => format!("an array of dtype {d}"),
                Err(_) => format!("a {}", obj.get_type().name()?),
            };
            return Err(PyTypeError::new_err(format!(
                "{name} must be a float32 numpy array of shape {expected}, got {kind}"
            )));
        };
    let tail_ok = shape.len() >= tail.len() && shape[shape.len() - tail.len()..] == *tail;
    if shape.len() != ndim || !tail_ok {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {expected}, got {shape:?}"
        )));
    }
    Ok((data, shape))
}

/// A float32 array of `lead` dimensions followed by `tail`, from flat values.
pub(crate) fn shaped<'py>(
    py: Python<'py>,
    flat: Vec<f32>,
    lead: &[usize],
    tail: &[usize],
) -> Bound<'py, PyAny> {
    let shape: Vec<usize> = lead.iter().chain(tail).copied().collect();
    ArrayD::from_shape_vec(IxDyn(&shape), flat)
        .expect("sizes match the shape")
        .into_pyarray(py)
        .into_any()
}

pub(crate) fn vec3_array<'py>(py: Python<'py>, v: &[Vec3], lead: &[usize]) -> Bound<'py, PyAny> {
    shaped(
        py,
        v.iter().flat_map(|p| p.to_array()).collect(),
        lead,
        &[3],
    )
}

pub(crate) fn quat_array<'py>(py: Python<'py>, q: &[Quat], lead: &[usize]) -> Bound<'py, PyAny> {
    shaped(
        py,
        q.iter().flat_map(|q| q.to_array()).collect(),
        lead,
        &[4],
    )
}

/// Matrices as numpy expects them, `m[row][col]`, so that `m @ [x, y, z, 1]` applies.
pub(crate) fn mat_array<'py>(py: Python<'py>, m: &[Mat4], lead: &[usize]) -> Bound<'py, PyAny> {
    shaped(
        py,
        m.iter()
            .flat_map(|m| m.transpose().to_cols_array())
            .collect(),
        lead,
        &[4, 4],
    )
}

/// Quaternions (x, y, z, w) from flat values, normalised; a zero or non-finite one is
/// a `ValueError` naming `name`.
pub(crate) fn quats_from(flat: &[f32], name: &str) -> PyResult<Vec<Quat>> {
    let q: Vec<Quat> = flat
        .chunks_exact(4)
        .map(|c| Quat::from_xyzw(c[0], c[1], c[2], c[3]).normalize())
        .collect();
    if q.iter().any(|q| !q.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} holds a zero or non-finite quaternion"
        )));
    }
    Ok(q)
}

/// Vectors from flat values; a non-finite one is a `ValueError` naming `name`.
pub(crate) fn vec3s_from(flat: &[f32], name: &str) -> PyResult<Vec<Vec3>> {
    let v: Vec<Vec3> = flat
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    if v.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} holds a non-finite value"
        )));
    }
    Ok(v)
}
