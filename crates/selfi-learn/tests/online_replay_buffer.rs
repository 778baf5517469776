//! The replay buffer: 38 online + 38 offline, the fallback when a part is
//! short, FIFO eviction, determinism, and the online part's file (exact round
//! trip, truncated and corrupted files refused with the file named).

use std::collections::HashSet;
use std::num::NonZeroUsize;
use std::path::PathBuf;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_learn::online::{
    ReplayBuffer, SyntheticShape, Transition, TransitionSource, read_transitions,
    synthetic_transitions,
};

fn rows(n: usize, source: TransitionSource, first_step: u64) -> Vec<Transition> {
    let shape = SyntheticShape {
        feature_dim: 8,
        points: 5,
        pedestrians: 1,
    };
    let mut t = synthetic_transitions(n, shape, source, first_step);
    for (i, t) in t.iter_mut().enumerate() {
        t.step = first_step + i as u64;
    }
    t
}

fn buffer(capacity: usize, online: usize, offline: usize) -> ReplayBuffer {
    let mut b = ReplayBuffer::new(
        NonZeroUsize::new(capacity).unwrap(),
        rows(offline, TransitionSource::Offline, 10_000),
    );
    for t in rows(online, TransitionSource::Online, 0) {
        b.push(t);
    }
    b
}

fn steps(batch: &[&Transition]) -> Vec<u64> {
    batch.iter().map(|t| t.step).collect()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("selfi-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_batch_is_38_distinct_online_rows_then_38_distinct_offline_rows() {
    let b = buffer(1000, 200, 300);
    let batch = b.sample(&mut ChaCha8Rng::seed_from_u64(1), 38, 38);
    assert_eq!(batch.len(), 76);
    assert!(
        batch[..38]
            .iter()
            .all(|t| t.source == TransitionSource::Online)
    );
    assert!(
        batch[38..]
            .iter()
            .all(|t| t.source == TransitionSource::Offline)
    );
    let distinct: HashSet<u64> = steps(&batch).into_iter().collect();
    assert_eq!(distinct.len(), 76);
    // Draws cover the parts, not just their first rows.
    let mut seen = HashSet::new();
    for seed in 0..20 {
        seen.extend(steps(&b.sample(
            &mut ChaCha8Rng::seed_from_u64(seed),
            38,
            38,
        )));
    }
    assert!(seen.iter().any(|s| *s >= 150 && *s < 200));
    assert!(seen.iter().any(|s| *s >= 10_250));
}

#[test]
fn a_short_part_is_topped_up_from_the_other() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    // Early online training: 10 online rows, the rest offline.
    let b = buffer(1000, 10, 300);
    assert_eq!(b.composition(38, 38), (10, 66));
    let batch = b.sample(&mut rng, 38, 38);
    assert_eq!(batch.len(), 76);
    assert_eq!(
        batch
            .iter()
            .filter(|t| t.source == TransitionSource::Online)
            .count(),
        10
    );
    assert!(
        batch[..10]
            .iter()
            .all(|t| t.source == TransitionSource::Online)
    );
    // A small offline part.
    let b = buffer(1000, 300, 5);
    assert_eq!(b.composition(38, 38), (71, 5));
    let batch = b.sample(&mut rng, 38, 38);
    assert!(
        batch[..71]
            .iter()
            .all(|t| t.source == TransitionSource::Online)
    );
    assert!(
        batch[71..]
            .iter()
            .all(|t| t.source == TransitionSource::Offline)
    );
    // Both short: everything, once.
    let b = buffer(1000, 10, 5);
    let batch = b.sample(&mut rng, 38, 38);
    assert_eq!(batch.len(), 15);
    assert_eq!(steps(&batch).into_iter().collect::<HashSet<_>>().len(), 15);
    // No online data at all (the first updates), or nothing at all.
    assert_eq!(buffer(10, 0, 100).composition(38, 38), (0, 76));
    assert!(buffer(10, 0, 0).sample(&mut rng, 38, 38).is_empty());
    // An all-online batch when asked for one.
    assert_eq!(buffer(1000, 100, 100).composition(76, 0), (76, 0));
}

#[test]
fn the_same_rng_state_draws_the_same_batch() {
    let b = buffer(1000, 200, 200);
    let a = steps(&b.sample(&mut ChaCha8Rng::seed_from_u64(7), 38, 38));
    let again = steps(&b.sample(&mut ChaCha8Rng::seed_from_u64(7), 38, 38));
    let other = steps(&b.sample(&mut ChaCha8Rng::seed_from_u64(8), 38, 38));
    assert_eq!(a, again);
    assert_ne!(a, other);
}

#[test]
fn the_online_part_is_a_bounded_fifo() {
    let b = buffer(5, 8, 3);
    assert_eq!(b.online_len(), 5);
    assert_eq!(b.pushed(), 8);
    assert_eq!(
        b.online().map(|t| t.step).collect::<Vec<_>>(),
        vec![3, 4, 5, 6, 7]
    );
    assert_eq!(b.offline_len(), 3);
}

#[test]
fn the_online_part_round_trips_exactly_and_sampling_continues_as_before() {
    let dir = scratch("round-trip");
    let path = dir.join("replay.safetensors");
    let mut b = buffer(50, 60, 20);
    // Flags, an offline-sourced row, a cloud larger than the dataset's
    // capacity and more pedestrians than it.
    let mut odd = rows(1, TransitionSource::Offline, 500).remove(0);
    odd.terminated = true;
    odd.intervention = true;
    odd.robot_id = 3;
    odd.episode = u64::MAX - 1;
    odd.objective.point_cloud = (0..300).map(|i| [i as f32 * 0.01, -1.0]).collect();
    odd.objective.pedestrians = vec![[[1.5, -0.5]; 8]; 9];
    b.push(odd);
    let mut cut = rows(1, TransitionSource::Online, 501).remove(0);
    cut.truncated = true;
    cut.objective.point_cloud.clear();
    cut.objective.pedestrians.clear();
    b.push(cut);
    b.save_online(&path).unwrap();

    let mut restored = buffer(50, 0, 20);
    restored.load_online(&path).unwrap();
    assert_eq!(restored.online_len(), 50);
    assert_eq!(restored.pushed(), b.pushed());
    let (a, r): (Vec<&Transition>, Vec<&Transition>) =
        (b.online().collect(), restored.online().collect());
    assert_eq!(a, r);
    for seed in 0..5 {
        let mut x = ChaCha8Rng::seed_from_u64(seed);
        let mut y = ChaCha8Rng::seed_from_u64(seed);
        assert_eq!(b.sample(&mut x, 38, 38), restored.sample(&mut y, 38, 38));
    }
    let (direct, header) = read_transitions(&path).unwrap();
    assert_eq!(direct.len(), 50);
    assert_eq!((header.capacity, header.pushed), (50, 62));

    // A smaller buffer cannot take it; nothing changes.
    let mut small = buffer(10, 4, 20);
    let err = small.load_online(&path).unwrap_err().to_string();
    assert!(
        err.contains("replay.safetensors") && err.contains("capacity"),
        "{err}"
    );
    assert_eq!(small.online_len(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn truncated_and_corrupted_files_are_refused_with_the_file_named() {
    let dir = scratch("corrupt");
    let good = dir.join("replay.safetensors");
    let b = buffer(100, 30, 5);
    b.save_online(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();

    let truncated = dir.join("truncated.safetensors");
    std::fs::write(&truncated, &bytes[..bytes.len() - 100]).unwrap();
    let flipped = dir.join("flipped.safetensors");
    let mut damaged = bytes.clone();
    let last = damaged.len() - 17;
    damaged[last] ^= 0x40;
    std::fs::write(&flipped, &damaged).unwrap();
    let garbage = dir.join("garbage.safetensors");
    std::fs::write(&garbage, b"not a safetensors file at all").unwrap();

    for (path, why) in [
        (&truncated, "safetensors"),
        (&flipped, "checksum"),
        (&garbage, "safetensors"),
    ] {
        let mut target = buffer(100, 7, 5);
        let err = target.load_online(path).unwrap_err().to_string();
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(err.contains(name) && err.contains(why), "{err}");
        assert_eq!(target.online_len(), 7, "a refused file changes nothing");
    }
    let missing = dir.join("missing.safetensors");
    let err = buffer(100, 0, 0)
        .load_online(&missing)
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.safetensors"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
