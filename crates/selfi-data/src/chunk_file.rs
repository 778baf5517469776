//! A chunk on disk: one safetensors file, written atomically and
//! deterministically, read back with every check the format allows.
//!
//! **Writing.** The safetensors header is written by this module (not by the
//! `safetensors` crate, whose `__metadata__` map is a `HashMap` and would
//! serialise in a random order), so that the same chunk always gives the
//! same bytes: `__metadata__` first with its keys sorted, then the tensors in
//! data order: the 4-byte types (`I32`, `F32`) first and the bytes (`U8`)
//! last, each group in schema order, so every tensor is aligned to its
//! element size. The header is padded with spaces to a multiple of 8 bytes,
//! as the reference implementation does. The file goes to `<name>.tmp`, is
//! fsynced and renamed onto its name, and the directory is fsynced
//! ([`selfi_eval::AtomicFile`]); its size and CRC-32 are returned for the
//! manifest.
//!
//! **Reading** checks, in order, and reports the chunk by file name: size
//! against the manifest (truncation), CRC-32 (corruption), the safetensors
//! structure (parsed by the `safetensors` crate), the `__metadata__` keys,
//! each tensor's presence, type and shape, and the value ranges.

use std::io::Write;
use std::path::Path;

use safetensors::SafeTensors;
use selfi_eval::{AtomicFile, AtomicWriteError};
use selfi_sim::parse_excerpt::{MESSAGE_CHARS, cap_message};

use crate::chunk::{Chunk, Column, ColumnRef};
use crate::dataset_error::DatasetError;
use crate::dataset_format::{
    CLOUD_CAPACITY, ElementType, FORMAT_NAME, FORMAT_VERSION, PEDESTRIAN_CAPACITY, TENSORS,
    TRACK_CAPACITY, TRACK_LENGTH, TensorSpec,
};

/// Where a chunk sits in its dataset (written into its `__metadata__`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkPlace {
    /// Chunk index (from 0).
    pub index: u32,
    /// Dataset row of the chunk's first row.
    pub first_row: u64,
}

/// Size and checksum of a written chunk file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkFileInfo {
    /// File size (bytes).
    pub bytes: u64,
    /// CRC-32 (IEEE, as `zlib.crc32`) of the whole file.
    pub crc32: u32,
}

/// The `__metadata__` of a chunk, keys sorted.
pub fn chunk_metadata(
    place: ChunkPlace,
    steps: usize,
    camera_size: usize,
) -> Vec<(&'static str, String)> {
    vec![
        ("camera_size", camera_size.to_string()),
        ("chunk_index", place.index.to_string()),
        ("cloud_capacity", CLOUD_CAPACITY.to_string()),
        ("first_row", place.first_row.to_string()),
        ("format", FORMAT_NAME.to_string()),
        ("pedestrian_capacity", PEDESTRIAN_CAPACITY.to_string()),
        ("steps", steps.to_string()),
        ("track_capacity", TRACK_CAPACITY.to_string()),
        ("track_length", TRACK_LENGTH.to_string()),
        ("version", FORMAT_VERSION.to_string()),
    ]
}

/// The schema in the order the data is stored: 4-byte types first.
fn data_order() -> Vec<&'static TensorSpec> {
    let mut order: Vec<&'static TensorSpec> = TENSORS.iter().collect();
    order.sort_by_key(|t| std::cmp::Reverse(t.element.size()));
    order
}

/// The columns of `chunk` in data order, checked against the schema.
fn ordered_columns<'a>(
    chunk: &'a Chunk,
    file: &str,
) -> Result<Vec<(&'static TensorSpec, ColumnRef<'a>)>, DatasetError> {
    let columns = chunk.columns();
    let n = chunk.len();
    data_order()
        .into_iter()
        .map(|spec| {
            let bad = |reason: String| DatasetError::ChunkTensor {
                file: file.to_string(),
                tensor: spec.name.to_string(),
                reason,
            };
            let (_, column) = columns
                .iter()
                .find(|(name, _)| *name == spec.name)
                .ok_or_else(|| bad("the chunk has no such column".into()))?;
            let type_ok = matches!(
                (spec.element, column),
                (ElementType::U8, ColumnRef::U8(_))
                    | (ElementType::I32, ColumnRef::I32(_))
                    | (ElementType::F32, ColumnRef::F32(_))
            );
            if !type_ok {
                return Err(bad(format!("column is not {}", spec.element.name())));
            }
            let expected = n * spec.row_len(chunk.camera_size);
            if column.len() != expected {
                return Err(bad(format!(
                    "{} elements for {n} rows, expected {expected}",
                    column.len()
                )));
            }
            Ok((spec, *column))
        })
        .collect()
}

/// The safetensors header of `columns` (JSON, padded to a multiple of 8).
fn header_json(
    columns: &[(&'static TensorSpec, ColumnRef<'_>)],
    metadata: &[(&'static str, String)],
    steps: usize,
    camera_size: usize,
) -> Vec<u8> {
    let quote = |s: &str| serde_json::to_string(s).expect("a string serialises to JSON");
    let meta: Vec<String> = metadata
        .iter()
        .map(|(k, v)| format!("{}:{}", quote(k), quote(v)))
        .collect();
    let mut entries = vec![format!("\"__metadata__\":{{{}}}", meta.join(","))];
    let mut offset = 0usize;
    for (spec, column) in columns {
        let len = column.len() * spec.element.size();
        let shape: Vec<String> = spec
            .shape(steps, camera_size)
            .iter()
            .map(|d| d.to_string())
            .collect();
        entries.push(format!(
            "{}:{{\"dtype\":\"{}\",\"shape\":[{}],\"data_offsets\":[{},{}]}}",
            quote(spec.name),
            spec.element.name(),
            shape.join(","),
            offset,
            offset + len
        ));
        offset += len;
    }
    let mut header = format!("{{{}}}", entries.join(",")).into_bytes();
    let padded = header.len().next_multiple_of(8);
    header.resize(padded, b' ');
    header
}

/// A writer that counts bytes and computes their CRC-32.
struct Hashing<'a> {
    file: &'a mut AtomicFile,
    hasher: crc32fast::Hasher,
    bytes: u64,
}

impl Hashing<'_> {
    fn put(&mut self, data: &[u8]) -> Result<(), AtomicWriteError> {
        self.hasher.update(data);
        self.bytes += data.len() as u64;
        self.file
            .write_all(data)
            .map_err(|source| AtomicWriteError {
                path: self.file.temp_path().to_path_buf(),
                stage: "write",
                source,
            })
    }

    /// Write 4-byte values little-endian, in blocks.
    fn put_words<T: Copy>(
        &mut self,
        values: &[T],
        to_le: impl Fn(T) -> [u8; 4],
    ) -> Result<(), AtomicWriteError> {
        let mut block = Vec::with_capacity(16 * 1024);
        for part in values.chunks(4096) {
            block.clear();
            block.extend(part.iter().flat_map(|&v| to_le(v)));
            self.put(&block)?;
        }
        Ok(())
    }
}

/// Write `chunk` atomically to `path` as chunk `place`; returns its size
/// and CRC-32. An empty chunk is refused.
pub fn write_chunk_file(
    path: &Path,
    chunk: &Chunk,
    place: ChunkPlace,
) -> Result<ChunkFileInfo, DatasetError> {
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if chunk.is_empty() {
        return Err(DatasetError::ChunkValue {
            file: file_name,
            tensor: "episode".into(),
            row: 0,
            reason: "a chunk needs at least one row".into(),
        });
    }
    let columns = ordered_columns(chunk, &file_name)?;
    let metadata = chunk_metadata(place, chunk.len(), chunk.camera_size);
    let header = header_json(&columns, &metadata, chunk.len(), chunk.camera_size);
    let mut file = AtomicFile::create(path)?;
    let mut out = Hashing {
        file: &mut file,
        hasher: crc32fast::Hasher::new(),
        bytes: 0,
    };
    out.put(&(header.len() as u64).to_le_bytes())?;
    out.put(&header)?;
    for (_, column) in &columns {
        match column {
            ColumnRef::U8(v) => out.put(v)?,
            ColumnRef::I32(v) => out.put_words(v, i32::to_le_bytes)?,
            ColumnRef::F32(v) => out.put_words(v, f32::to_le_bytes)?,
        }
    }
    let info = ChunkFileInfo {
        bytes: out.bytes,
        crc32: out.hasher.finalize(),
    };
    file.commit()?;
    Ok(info)
}

/// What the manifest says about a chunk, for [`read_chunk_file`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkExpectation {
    /// Where the chunk sits.
    pub place: ChunkPlace,
    /// Rows.
    pub steps: usize,
    /// Camera size `H`.
    pub camera_size: usize,
    /// Size and checksum.
    pub file: ChunkFileInfo,
}

/// Check the size of the chunk at `path` against the manifest (cheap: no read).
pub fn check_chunk_size(path: &Path, expected_bytes: u64) -> Result<(), DatasetError> {
    let file = file_label(path);
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(DatasetError::ChunkMissing { file });
        }
        Err(e) => return Err(DatasetError::io(path, e)),
    };
    if meta.len() != expected_bytes {
        return Err(DatasetError::ChunkSize {
            file,
            expected: expected_bytes,
            found: meta.len(),
        });
    }
    Ok(())
}

fn file_label(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// Read and fully validate the chunk at `path` (see the module docs).
pub fn read_chunk_file(path: &Path, expected: &ChunkExpectation) -> Result<Chunk, DatasetError> {
    let file = file_label(path);
    check_chunk_size(path, expected.file.bytes)?;
    let bytes = std::fs::read(path).map_err(|e| DatasetError::io(path, e))?;
    let crc = crc32fast::hash(&bytes);
    if crc != expected.file.crc32 {
        return Err(DatasetError::ChunkChecksum {
            file,
            expected: expected.file.crc32,
            found: crc,
        });
    }
    decode_chunk(&bytes, &file, expected)
}

/// Decode and validate the bytes of a chunk file named `file`.
pub fn decode_chunk(
    bytes: &[u8],
    file: &str,
    expected: &ChunkExpectation,
) -> Result<Chunk, DatasetError> {
    let (header_len, metadata) =
        SafeTensors::read_metadata(bytes).map_err(|e| DatasetError::ChunkFormat {
            file: file.to_string(),
            reason: cap_message(&e.to_string(), MESSAGE_CHARS),
        })?;
    let data = &bytes[8 + header_len..];

    let wanted = chunk_metadata(expected.place, expected.steps, expected.camera_size);
    let found = metadata.metadata().clone().unwrap_or_default();
    for (key, value) in &wanted {
        let got = found.get(*key);
        if got != Some(value) {
            return Err(DatasetError::ChunkMetadata {
                file: file.to_string(),
                key: key.to_string(),
                expected: value.clone(),
                found: got.cloned().unwrap_or_else(|| "<missing>".into()),
            });
        }
    }

    let names = metadata.tensors();
    if let Some(extra) = names
        .keys()
        .filter(|n| crate::tensor_spec(n).is_none())
        .min()
    {
        return Err(DatasetError::ChunkTensor {
            file: file.to_string(),
            tensor: extra.clone(),
            reason: "not part of the HuRoN-sim schema".into(),
        });
    }
    let bad = |tensor: &str, reason: String| DatasetError::ChunkTensor {
        file: file.to_string(),
        tensor: tensor.to_string(),
        reason,
    };
    let chunk = Chunk::from_columns(
        expected.camera_size,
        |name| {
            let spec = crate::tensor_spec(name)
                .ok_or_else(|| bad(name, "not part of the HuRoN-sim schema".into()))?;
            let info = metadata
                .info(name)
                .ok_or_else(|| bad(name, "missing".into()))?;
            if info.dtype != spec.element.dtype() {
                return Err(bad(
                    name,
                    format!("dtype {:?}, expected {}", info.dtype, spec.element.name()),
                ));
            }
            let shape = spec.shape(expected.steps, expected.camera_size);
            if info.shape != shape {
                return Err(bad(
                    name,
                    format!("shape {:?}, expected {shape:?}", info.shape),
                ));
            }
            let (start, end) = info.data_offsets;
            let raw = data
                .get(start..end)
                .ok_or_else(|| bad(name, "data offsets out of the file".into()))?;
            Ok(match spec.element {
                ElementType::U8 => Column::U8(raw.to_vec()),
                ElementType::I32 => Column::I32(
                    raw.chunks_exact(4)
                        .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                        .collect(),
                ),
                ElementType::F32 => Column::F32(
                    raw.chunks_exact(4)
                        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                        .collect(),
                ),
            })
        },
        |name| bad(name, "wrong element type".into()),
    )?;
    chunk
        .check_values()
        .map_err(|issue| DatasetError::ChunkValue {
            file: file.to_string(),
            tensor: issue.tensor.to_string(),
            row: issue.row,
            reason: issue.reason,
        })?;
    Ok(chunk)
}
