//! The manifest: one row per clip read (per file that failed, one row with its error),
//! as Parquet, so that pandas, DuckDB or polars can query a corpus.
//!
//! Columns: `file`, `hash` (SHA-256 of the file's bytes, hex), `group`, `clip` (its
//! index in the group), `animation` (a glTF animation's name), `frames`, `fps`,
//! `duration` (seconds), `scale` (what positions were multiplied by), `units` (what
//! `--units auto` took the file's units for), `status` (`ok`, `failed`, `skipped`),
//! `error`, `line`, `column` (from 1), `warnings` (one a line). Missing values are
//! nulls.

use crate::io::Error;
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::record::Field;
use parquet::schema::parser::parse_message_type;
use std::path::Path;
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Status {
    Ok,
    Failed,
    /// The same bytes as a file before it: stored once, this row names that clip.
    Skipped,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed => "failed",
            Status::Skipped => "skipped",
        }
    }

    fn parse(s: &str) -> Option<Status> {
        [Status::Ok, Status::Failed, Status::Skipped]
            .into_iter()
            .find(|x| x.name() == s)
    }
}

/// One row of the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub file: String,
    pub hash: String,
    pub group: Option<String>,
    pub clip: Option<i64>,
    pub animation: Option<String>,
    pub frames: Option<i64>,
    pub fps: Option<f64>,
    pub duration: Option<f64>,
    pub scale: Option<f64>,
    pub units: Option<String>,
    pub status: Status,
    pub error: Option<String>,
    pub line: Option<i64>,
    pub column: Option<i64>,
    pub warnings: Option<String>,
}

impl Row {
    /// A file that could not be read.
    pub fn failed(file: String, hash: String, error: String, at: Option<(usize, usize)>) -> Row {
        Row {
            file,
            hash,
            group: None,
            clip: None,
            animation: None,
            frames: None,
            fps: None,
            duration: None,
            scale: None,
            units: None,
            status: Status::Failed,
            error: Some(error),
            line: at.map(|a| a.0 as i64),
            column: at.map(|a| a.1 as i64),
            warnings: None,
        }
    }
}

const SCHEMA: &str = "
message manifest {
  REQUIRED BYTE_ARRAY file (UTF8);
  REQUIRED BYTE_ARRAY hash (UTF8);
  OPTIONAL BYTE_ARRAY group (UTF8);
  OPTIONAL INT64 clip;
  OPTIONAL BYTE_ARRAY animation (UTF8);
  OPTIONAL INT64 frames;
  OPTIONAL DOUBLE fps;
  OPTIONAL DOUBLE duration;
  OPTIONAL DOUBLE scale;
  OPTIONAL BYTE_ARRAY units (UTF8);
  REQUIRED BYTE_ARRAY status (UTF8);
  OPTIONAL BYTE_ARRAY error (UTF8);
  OPTIONAL INT64 line;
  OPTIONAL INT64 column;
  OPTIONAL BYTE_ARRAY warnings (UTF8);
}";

/// Values and definition levels (1 present, 0 null) of an optional column.
fn levels<T: Clone>(v: impl Iterator<Item = Option<T>>) -> (Vec<T>, Vec<i16>) {
    let (mut vals, mut defs) = (Vec::new(), Vec::new());
    for x in v {
        defs.push(x.is_some() as i16);
        vals.extend(x);
    }
    (vals, defs)
}

fn bytes(s: &str) -> ByteArray {
    ByteArray::from(s.as_bytes().to_vec())
}

/// The manifest as Parquet bytes.
pub fn to_parquet(rows: &[Row]) -> Vec<u8> {
    let pq = |e: parquet::errors::ParquetError| -> ! { panic!("writing Parquet to memory: {e}") };
    let schema = Arc::new(parse_message_type(SCHEMA).unwrap_or_else(|e| pq(e)));
    let props = Arc::new(WriterProperties::builder().build());
    let mut out = Vec::new();
    {
        let mut w = SerializedFileWriter::new(&mut out, schema, props).unwrap_or_else(|e| pq(e));
        let mut rg = w.next_row_group().unwrap_or_else(|e| pq(e));
        let strs = |f: &dyn Fn(&Row) -> Option<&str>| levels(rows.iter().map(|r| f(r).map(bytes)));
        let mut column = 0;
        while let Some(mut col) = rg.next_column().unwrap_or_else(|e| pq(e)) {
            let r = match column {
                0 | 1 | 10 => {
                    let f = |r: &Row| match column {
                        0 => bytes(&r.file),
                        1 => bytes(&r.hash),
                        _ => bytes(r.status.name()),
                    };
                    let v: Vec<ByteArray> = rows.iter().map(f).collect();
                    col.typed::<ByteArrayType>().write_batch(&v, None, None)
                }
                2 | 4 | 9 | 11 | 14 => {
                    let (v, d) = strs(&|r: &Row| match column {
                        2 => r.group.as_deref(),
                        4 => r.animation.as_deref(),
                        9 => r.units.as_deref(),
                        11 => r.error.as_deref(),
                        _ => r.warnings.as_deref(),
                    });
                    col.typed::<ByteArrayType>().write_batch(&v, Some(&d), None)
                }
                3 | 5 | 12 | 13 => {
                    let (v, d) = levels(rows.iter().map(|r| match column {
                        3 => r.clip,
                        5 => r.frames,
                        12 => r.line,
                        _ => r.column,
                    }));
                    col.typed::<Int64Type>().write_batch(&v, Some(&d), None)
                }
                _ => {
                    let (v, d) = levels(rows.iter().map(|r| match column {
                        6 => r.fps,
                        7 => r.duration,
                        _ => r.scale,
                    }));
                    col.typed::<DoubleType>().write_batch(&v, Some(&d), None)
                }
            };
            r.unwrap_or_else(|e| pq(e));
            col.close().unwrap_or_else(|e| pq(e));
            column += 1;
        }
        rg.close().unwrap_or_else(|e| pq(e));
        w.close().unwrap_or_else(|e| pq(e));
    }
    out
}

/// Reads a manifest this module wrote.
pub fn read(path: &Path) -> Result<Vec<Row>, Error> {
    let bad = |m: String| Error::Invalid {
        path: path.to_path_buf(),
        message: m,
    };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let reader = SerializedFileReader::new(file).map_err(|e| bad(format!("not Parquet: {e}")))?;
    let iter = reader
        .get_row_iter(None)
        .map_err(|e| bad(format!("unreadable rows: {e}")))?;
    let mut rows = Vec::new();
    for record in iter {
        let record = record.map_err(|e| bad(format!("unreadable row: {e}")))?;
        let mut r = Row::failed(String::new(), String::new(), String::new(), None);
        r.error = None;
        for (name, field) in record.get_column_iter() {
            let s = match field {
                Field::Str(s) => Some(s.clone()),
                _ => None,
            };
            let i = match field {
                Field::Long(v) => Some(*v),
                _ => None,
            };
            let d = match field {
                Field::Double(v) => Some(*v),
                _ => None,
            };
            match name.as_str() {
                "file" => r.file = s.unwrap_or_default(),
                "hash" => r.hash = s.unwrap_or_default(),
                "group" => r.group = s,
                "clip" => r.clip = i,
                "animation" => r.animation = s,
                "frames" => r.frames = i,
                "fps" => r.fps = d,
                "duration" => r.duration = d,
                "scale" => r.scale = d,
                "units" => r.units = s,
                "status" => {
                    r.status = s.as_deref().and_then(Status::parse).ok_or_else(|| {
                        bad(format!("a status other than ok, failed, skipped: {field}"))
                    })?
                }
                "error" => r.error = s,
                "line" => r.line = i,
                "column" => r.column = i,
                "warnings" => r.warnings = s,
                _ => {}
            }
        }
        rows.push(r);
    }
    Ok(rows)
}
