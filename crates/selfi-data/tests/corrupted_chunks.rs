//! A truncated, corrupted, missing or malformed chunk (or manifest) is
//! detected and reported by file name, never a panic.

mod common;

use common::{Scratch, write_synthetic};
use selfi_data::{Dataset, DatasetError, Manifest, chunk_file_name};

fn dataset(name: &str) -> Scratch {
    let dir = Scratch::new(name);
    write_synthetic(dir.path(), 1, 12, 4);
    dir
}

#[test]
fn a_flipped_byte_is_a_checksum_error_naming_the_chunk() {
    let dir = dataset("flip");
    let path = dir.path().join(chunk_file_name(1));
    let mut bytes = std::fs::read(&path).unwrap();
    let k = bytes.len() - 100;
    bytes[k] ^= 0x40;
    std::fs::write(&path, &bytes).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    ds.read_chunk(0).unwrap();
    let err = ds.read_chunk(1).unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkChecksum { file, .. } if file == "chunk-000001.safetensors"),
        "{err}"
    );
    assert!(
        err.to_string().contains("chunk-000001.safetensors"),
        "{err}"
    );
    let err = ds.verify().unwrap_err();
    assert!(
        err.to_string().contains("chunk-000001.safetensors"),
        "{err}"
    );
}

#[test]
fn a_truncated_chunk_is_found_on_open_by_name() {
    let dir = dataset("truncate");
    let path = dir.path().join(chunk_file_name(2));
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = Dataset::open(dir.path()).unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkSize { file, found, .. }
            if file == "chunk-000002.safetensors" && *found == (bytes.len() / 2) as u64),
        "{err}"
    );
    assert!(err.to_string().contains("truncated"), "{err}");
}

#[test]
fn a_missing_chunk_is_named() {
    let dir = dataset("missing");
    std::fs::remove_file(dir.path().join(chunk_file_name(0))).unwrap();
    let err = Dataset::open(dir.path()).unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkMissing { file } if file == "chunk-000000.safetensors"),
        "{err}"
    );
}

/// Corrupt a chunk and record the corrupted file's size and CRC in the
/// manifest, so that the structural checks behind the checksum are reached.
fn corrupt_consistently(dir: &std::path::Path, index: usize, edit: impl FnOnce(&mut Vec<u8>)) {
    let path = dir.join(chunk_file_name(index as u32));
    let mut bytes = std::fs::read(&path).unwrap();
    edit(&mut bytes);
    std::fs::write(&path, &bytes).unwrap();
    let manifest_path = dir.join("manifest.json");
    let mut m = Manifest::load(&manifest_path).unwrap();
    m.chunks[index].bytes = bytes.len() as u64;
    m.chunks[index].crc32 = crc32fast::hash(&bytes);
    m.save(&manifest_path).unwrap();
}

#[test]
fn a_broken_header_is_a_format_error_naming_the_chunk() {
    let dir = dataset("header");
    corrupt_consistently(dir.path(), 1, |b| b[9] = b'#');
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(1)
        .unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkFormat { file, .. } if file == "chunk-000001.safetensors"),
        "{err}"
    );
}

#[test]
fn garbage_and_empty_files_do_not_panic() {
    let dir = dataset("garbage");
    corrupt_consistently(dir.path(), 0, |b| {
        b.clear();
        b.extend_from_slice(&[0xFF; 7]);
    });
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(0)
        .unwrap_err();
    assert!(
        err.to_string().contains("chunk-000000.safetensors"),
        "{err}"
    );
    corrupt_consistently(dir.path(), 1, |b| b.clear());
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(1)
        .unwrap_err();
    assert!(
        err.to_string().contains("chunk-000001.safetensors"),
        "{err}"
    );
}

#[test]
fn an_out_of_range_value_is_reported_with_tensor_and_row() {
    let dir = dataset("value");
    // The `truncated` flags are the last U8 tensors but one group; find the
    // `intervention` tensor's bytes through the header and write code 9.
    corrupt_consistently(dir.path(), 2, |b| {
        let (n, meta) = safetensors::SafeTensors::read_metadata(b).unwrap();
        let (start, _) = meta.info("intervention").unwrap().data_offsets;
        b[8 + n + start + 1] = 9;
    });
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(2)
        .unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkValue { file, tensor, row, .. }
            if file == "chunk-000002.safetensors" && tensor == "intervention" && *row == 1),
        "{err}"
    );
}

#[test]
fn a_chunk_swapped_for_another_is_caught_by_its_metadata() {
    let dir = dataset("swap");
    let a = std::fs::read(dir.path().join(chunk_file_name(0))).unwrap();
    corrupt_consistently(dir.path(), 1, |b| *b = a.clone());
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(1)
        .unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkMetadata { file, key, .. }
            if file == "chunk-000001.safetensors" && key == "chunk_index"),
        "{err}"
    );
}

#[test]
fn a_corrupted_manifest_is_named() {
    let dir = dataset("manifest");
    let path = dir.path().join("manifest.json");
    std::fs::write(
        &path,
        b"{\"format\": \"huron-sim\", \"version\": 1, \"dataset\": ",
    )
    .unwrap();
    let err = Dataset::open(dir.path()).unwrap_err();
    assert!(matches!(err, DatasetError::ManifestJson { .. }), "{err}");
    assert!(err.to_string().contains("manifest.json"), "{err}");
    std::fs::write(&path, b"{\"format\": \"huron-sim\", \"version\": 2}").unwrap();
    let err = Dataset::open(dir.path()).unwrap_err().to_string();
    // The value as written in the file, not Rust's `Some(2)`.
    assert!(
        err.contains("`version`") || err.contains("version"),
        "{err}"
    );
    assert!(err.contains("is 2,"), "{err}");
    assert!(!err.contains("Some("), "{err}");
    std::fs::write(&path, b"{\"format\": \"huron-sim\"}").unwrap();
    let err = Dataset::open(dir.path()).unwrap_err().to_string();
    assert!(err.contains("is missing"), "{err}");
    assert!(!err.contains("None"), "{err}");
    std::fs::write(&path, b"{\"format\": \"something-else\", \"version\": 1}").unwrap();
    let err = Dataset::open(dir.path()).unwrap_err().to_string();
    assert!(err.contains("is \"something-else\", expected"), "{err}");
    assert!(!err.contains("Some("), "{err}");
}

/// Overwrite the `step` values of chunk `index` from `row` on with
/// `first, first + 1, ...`, recording the forged file's CRC in the manifest.
fn forge_steps(dir: &std::path::Path, index: usize, row: usize, first: i32) {
    corrupt_consistently(dir, index, |b| {
        let (n, meta) = safetensors::SafeTensors::read_metadata(b).unwrap();
        let (start, end) = meta.info("step").unwrap().data_offsets;
        let rows = (end - start) / 4;
        for (k, r) in (row..rows).enumerate() {
            let at = 8 + n + start + 4 * r;
            b[at..at + 4].copy_from_slice(&(first + k as i32).to_le_bytes());
        }
    });
}

#[test]
fn a_step_gap_under_a_forged_checksum_is_refused_naming_the_chunk_and_the_gap() {
    // One episode of 12 steps in chunks of 4: chunk 1 holds steps 4..=7;
    // forge it to 4, 5, 7, 8 with a valid checksum.
    let dir = dataset("step-gap");
    forge_steps(dir.path(), 1, 2, 7);
    let ds = Dataset::open(dir.path()).unwrap();
    ds.read_chunk(0).unwrap();
    let err = ds.read_chunk(1).unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkValue { file, tensor, row, .. }
            if file == "chunk-000001.safetensors" && tensor == "step" && *row == 2),
        "{err}"
    );
    let msg = err.to_string();
    assert!(msg.contains("from step 5 to step 7"), "{msg}");
    assert!(msg.contains("6..=6 missing"), "{msg}");
    let err = ds.chunks().collect::<Result<Vec<_>, _>>().unwrap_err();
    assert!(
        err.to_string().contains("chunk-000001.safetensors"),
        "{err}"
    );
}

#[test]
fn a_step_gap_at_a_chunk_boundary_is_refused_by_every_reader() {
    // Chunk 1 forged to 5..=8: contiguous inside, but chunk 0 ends at 3.
    let dir = dataset("boundary-gap");
    forge_steps(dir.path(), 1, 0, 5);
    let ds = Dataset::open(dir.path()).unwrap();
    let err = ds.chunks().collect::<Result<Vec<_>, _>>().unwrap_err();
    assert!(
        matches!(&err, DatasetError::ChunkValue { file, tensor, row, .. }
            if file == "chunk-000001.safetensors" && tensor == "step" && *row == 0),
        "{err}"
    );
    assert!(err.to_string().contains("4..=4 missing"), "{err}");
    assert!(ds.verify().is_err());

    // The last chunk forged to 9..=12: it ends past the manifest's 12 steps.
    let dir = dataset("end-gap");
    forge_steps(dir.path(), 2, 0, 9);
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(2)
        .unwrap_err();
    assert!(
        err.to_string().contains("chunk-000002.safetensors")
            && err.to_string().contains("ends in this chunk at step 12"),
        "{err}"
    );

    // The first chunk forged to 1..=4: an episode starts at step 0.
    let dir = dataset("start-gap");
    forge_steps(dir.path(), 0, 0, 1);
    let err = Dataset::open(dir.path())
        .unwrap()
        .read_chunk(0)
        .unwrap_err();
    assert!(err.to_string().contains("expected 0"), "{err}");
}

#[test]
fn a_manifest_with_a_huge_bad_line_is_not_quoted_whole() {
    let dir = dataset("huge-manifest");
    let path = dir.path().join("manifest.json");
    let huge = "m".repeat(5_000_000);
    for text in [
        format!("{{\"format\": \"huron-sim\", \"version\": 1, \"dataset\": \"{huge}"),
        format!("{{\"format\": \"{huge}\", \"version\": 1}}"),
        format!("{{\"format\": \"huron-sim\", \"version\": 1, \"dataset\": \"{huge}\"}}"),
    ] {
        std::fs::write(&path, text).unwrap();
        let msg = Dataset::open(dir.path()).unwrap_err().to_string();
        assert!(msg.len() < 2_000, "{} bytes", msg.len());
        assert!(msg.contains("manifest.json"), "{msg}");
    }
}
