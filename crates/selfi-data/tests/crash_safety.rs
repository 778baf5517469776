//! A crash loses at most the chunk in progress: leftover temporary files
//! and unlisted chunks are ignored, and re-opening appends after the last
//! complete chunk.

mod common;

use common::{Scratch, episode_info, header, random_step};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_data::{Dataset, DatasetWriter, chunk_file_name};

#[test]
fn a_dropped_writer_keeps_complete_chunks_and_reopening_appends() {
    let dir = Scratch::new("crash");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut all = Vec::new();
    {
        let mut w = DatasetWriter::open(dir.path(), header(), 4).unwrap();
        w.begin_episode(episode_info(0)).unwrap();
        for s in 0..10 {
            let row = random_step(&mut rng, 0, s);
            w.push(&row).unwrap();
            all.push(row);
        }
        // "Crash": rows 8 and 9 are only buffered.
        assert_eq!(w.persisted_rows(), 8);
    }
    // A temp file of an interrupted write and an orphan chunk (renamed just
    // before the crash, never listed) are left behind.
    std::fs::write(dir.path().join("chunk-000002.safetensors.tmp"), b"partial").unwrap();
    std::fs::write(dir.path().join("manifest.json.tmp"), b"{").unwrap();
    std::fs::write(dir.path().join(chunk_file_name(2)), b"orphan").unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.steps(), 8);
    assert_eq!(
        ds.ignored_files(),
        &[
            "chunk-000002.safetensors".to_string(),
            "chunk-000002.safetensors.tmp".to_string(),
            "manifest.json.tmp".to_string()
        ]
    );
    assert!(!ds.manifest().episodes[0].complete);
    ds.verify().unwrap();

    // Re-open: episode 0 continues at step 8.
    let mut w = DatasetWriter::open(dir.path(), header(), 4).unwrap();
    assert_eq!(w.begin_episode(episode_info(0)).unwrap(), 8);
    // A row that does not continue the episode is refused.
    let wrong = random_step(&mut rng, 0, 3);
    let err = w.push(&wrong).unwrap_err();
    assert!(err.to_string().contains("expected step 8"), "{err}");
    for s in 8..11 {
        w.push(
            &all.get(s as usize)
                .cloned()
                .unwrap_or_else(|| random_step(&mut rng, 0, s)),
        )
        .unwrap();
    }
    w.end_episode(0);
    w.finish().unwrap();

    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.steps(), 11);
    assert_eq!(ds.chunk_count(), 3);
    assert!(ds.manifest().episodes[0].complete);
    ds.verify().unwrap();
    // The orphan was overwritten by the real chunk 2, and the stale temp
    // files were reused (and renamed) by the atomic writes.
    let chunk = ds.read_chunk(2).unwrap();
    assert_eq!(chunk.step, vec![8, 9, 10]);
    assert_eq!(chunk.row(0).unwrap(), all[8]);
    assert!(ds.ignored_files().is_empty(), "{:?}", ds.ignored_files());
}

#[test]
fn a_crash_before_the_first_chunk_leaves_an_empty_dataset() {
    let dir = Scratch::new("crash-early");
    {
        let mut w = DatasetWriter::open(dir.path(), header(), 100).unwrap();
        w.begin_episode(episode_info(0)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        w.push(&random_step(&mut rng, 0, 0)).unwrap();
    }
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!((ds.steps(), ds.chunk_count()), (0, 0));
    assert!(ds.manifest().episodes.is_empty());
    let mut w = DatasetWriter::open(dir.path(), header(), 100).unwrap();
    assert_eq!(w.begin_episode(episode_info(0)).unwrap(), 0);
}

#[test]
fn a_complete_episode_cannot_be_reopened() {
    let dir = Scratch::new("complete");
    common::write_synthetic(dir.path(), 1, 3, 2);
    let mut w = DatasetWriter::open(dir.path(), header(), 2).unwrap();
    let err = w.begin_episode(episode_info(0)).unwrap_err();
    assert!(err.to_string().contains("complete"), "{err}");
    // Another building under the same id is a mismatch.
    let mut other = episode_info(1);
    other.building_seed = 1;
    assert!(w.begin_episode(other).is_ok(), "episode 1 is new");
}
