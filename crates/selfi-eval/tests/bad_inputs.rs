//! Bad inputs a careful user tried (issue 14): episode sizes that would run
//! for ever, and a trajectory log line too long to quote. Each is refused
//! naming the field (or the line), with a message of bounded length.

use selfi_eval::EpisodeConfig;
use selfi_eval::episode::{MAX_EPISODE_TIME, MAX_LAPS};
use selfi_eval::trajectory_log::{StepRecord, TrajectoryLogError, read_trajectory_str};

#[test]
fn laps_and_max_time_beyond_their_bounds_are_refused_naming_field_and_bound() {
    let c = EpisodeConfig {
        laps: 1_000_000_000,
        ..EpisodeConfig::default()
    };
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("episode.laps") && e.contains("1000"), "{e}");
    for max_time in [1e12, f32::INFINITY, f32::NAN, 0.0] {
        let c = EpisodeConfig {
            max_time,
            ..EpisodeConfig::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("episode.max_time") && e.contains("86400"), "{e}");
    }
    EpisodeConfig {
        laps: MAX_LAPS,
        max_time: MAX_EPISODE_TIME,
        ..EpisodeConfig::default()
    }
    .validate()
    .expect("at the bounds");
}

#[test]
fn a_huge_bad_log_line_is_not_quoted_whole() {
    let huge = "q".repeat(5_000_000);
    for text in [
        format!("{{\"format\": \"selfi-trajectory\", \"version\": \"{huge}\n"),
        format!("{{\"format\": \"{huge}\"}}\n"),
        format!("{{\"format\": \"selfi-trajectory\", \"oops\": \"{huge}\n"),
    ] {
        let err = read_trajectory_str::<StepRecord>(&text, "run.jsonl").unwrap_err();
        let msg = err.to_string();
        assert!(msg.len() < 2_000, "{} bytes: {}", msg.len(), &msg[..300]);
        assert!(msg.contains("run.jsonl"), "{msg}");
        if let TrajectoryLogError::Json { line, .. } = err {
            assert_eq!(line, 1);
        }
    }
}
