//! Appending to a dataset made with another format or configuration, or
//! writing into a directory that is not a dataset, is refused and changes
//! nothing on disk.

mod common;

use common::{Scratch, header, write_synthetic};
use selfi_data::{DatasetError, DatasetWriter};

fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn another_seed_or_camera_is_refused_naming_the_field() {
    let dir = Scratch::new("mismatch");
    write_synthetic(dir.path(), 1, 5, 2);
    let before = snapshot(dir.path());

    let mut h = header();
    h.seed += 1;
    let err = DatasetWriter::open(dir.path(), h, 2).unwrap_err();
    assert!(
        matches!(&err, DatasetError::ManifestMismatch { field, .. } if field == "dataset.seed"),
        "{err}"
    );
    let mut h = header();
    h.camera_size = 64;
    let err = DatasetWriter::open(dir.path(), h, 2).unwrap_err();
    assert!(err.to_string().contains("dataset.camera_size"), "{err}");
    let mut h = header();
    h.config = serde_json::json!({"synthetic": false});
    let err = DatasetWriter::open(dir.path(), h, 2).unwrap_err();
    assert!(
        err.to_string().contains("dataset.config.synthetic"),
        "{err}"
    );
    assert_eq!(snapshot(dir.path()), before, "a refusal changes nothing");

    // The matching header re-opens it.
    let w = DatasetWriter::open(dir.path(), header(), 2).unwrap();
    assert_eq!(w.persisted_rows(), 5);
}

#[test]
fn a_foreign_directory_is_refused() {
    let dir = Scratch::new("foreign");
    std::fs::write(dir.path().join("notes.txt"), b"my thesis").unwrap();
    let err = DatasetWriter::open(dir.path(), header(), 2).unwrap_err();
    assert!(
        matches!(err, DatasetError::ForeignDirectory { .. }),
        "{err}"
    );
    assert!(!dir.path().join("manifest.json").exists());
}
