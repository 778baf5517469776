//! Write -> read gives back exactly the rows; the files are standard
//! safetensors; writing is deterministic to the byte.

mod common;

use common::{Scratch, write_synthetic};
use safetensors::SafeTensors;
use selfi_data::{Dataset, FORMAT_NAME, TENSORS, chunk_file_name};

#[test]
fn rows_round_trip_through_chunks() {
    let dir = Scratch::new("round-trip");
    // 2 episodes x 9 rows, 4 rows per chunk: chunks of 4, 4, 4, 4, 2.
    let rows = write_synthetic(dir.path(), 2, 9, 4);
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.chunk_count(), 5);
    assert_eq!(ds.steps(), 18);
    assert_eq!(ds.camera_size(), common::H);
    let counts: Vec<u64> = ds.manifest().chunks.iter().map(|c| c.steps).collect();
    assert_eq!(counts, vec![4, 4, 4, 4, 2]);
    // Chunk 2 holds rows 8..12: the last of episode 0 and the first 3 of episode 1.
    assert_eq!(ds.manifest().chunks[2].episodes, vec![0, 1]);
    let mut read = Vec::new();
    for chunk in ds.chunks() {
        let chunk = chunk.unwrap();
        for i in 0..chunk.len() {
            read.push(chunk.row(i).unwrap());
        }
    }
    assert_eq!(read.len(), rows.len());
    for (a, b) in rows.iter().zip(&read) {
        assert_eq!(a, b, "episode {} step {}", a.episode, a.step);
    }
    let report = ds.verify().unwrap();
    assert_eq!((report.chunks, report.steps), (5, 18));
    let summary = ds.summary();
    assert_eq!((summary.episodes, summary.complete_episodes), (2, 2));
    assert_eq!(summary.buildings, 2);
    // Interventions: steps 3 of each episode (step % 7 == 3): 2 in all.
    assert_eq!(summary.interventions, 2);
    assert!((summary.robot_hours - 18.0 / 3.0 / 3600.0).abs() < 1e-9);
    assert!(ds.ignored_files().is_empty(), "{:?}", ds.ignored_files());
}

#[test]
fn chunks_are_standard_safetensors_with_metadata() {
    let dir = Scratch::new("safetensors");
    write_synthetic(dir.path(), 1, 5, 8);
    let bytes = std::fs::read(dir.path().join(chunk_file_name(0))).unwrap();
    let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
    let m = meta.metadata().clone().unwrap();
    assert_eq!(m["format"], FORMAT_NAME);
    assert_eq!(m["version"], "1");
    assert_eq!(m["chunk_index"], "0");
    assert_eq!(m["camera_size"], common::H.to_string());
    assert_eq!(m["steps"], "5");
    let st = SafeTensors::deserialize(&bytes).unwrap();
    assert_eq!(st.len(), TENSORS.len());
    let frame = st.tensor("frame").unwrap();
    assert_eq!(frame.shape(), &[5, 6, common::H, common::H]);
    assert_eq!(frame.dtype(), safetensors::Dtype::U8);
    let tracks = st.tensor("ped_tracks").unwrap();
    assert_eq!(tracks.shape(), &[5, 8, 8, 2]);
    let cloud = st.tensor("cloud").unwrap();
    assert_eq!(cloud.shape(), &[5, 256, 2]);
    assert_eq!(cloud.dtype(), safetensors::Dtype::F32);
    // Every tensor is aligned to its element size.
    let (n, meta) = SafeTensors::read_metadata(&bytes).unwrap();
    assert_eq!((8 + n) % 8, 0);
    for spec in TENSORS {
        let info = meta.info(spec.name).unwrap();
        assert_eq!(
            info.data_offsets.0 % spec.element.size(),
            0,
            "{}",
            spec.name
        );
    }
}

#[test]
fn the_same_rows_give_the_same_bytes() {
    let a = Scratch::new("bytes-a");
    let b = Scratch::new("bytes-b");
    write_synthetic(a.path(), 2, 6, 5);
    write_synthetic(b.path(), 2, 6, 5);
    let mut names: Vec<String> = std::fs::read_dir(a.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 4, "{names:?}");
    for name in names {
        let x = std::fs::read(a.path().join(&name)).unwrap();
        let y = std::fs::read(b.path().join(&name)).unwrap();
        assert!(x == y, "{name} differs");
    }
}

#[test]
fn schema_and_chunk_columns_agree() {
    let chunk = selfi_data::Chunk::new(4);
    let names: Vec<&str> = chunk.columns().iter().map(|(n, _)| *n).collect();
    let schema: Vec<&str> = TENSORS.iter().map(|t| t.name).collect();
    assert_eq!(names, schema);
}
