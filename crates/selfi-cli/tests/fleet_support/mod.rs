//! What the networked CLI tests (`fleet_cli.rs`, `fleet_faults.rs`,
//! `watch_fleet.rs`) share: the binary, a fresh temporary directory, a free
//! loopback endpoint, and a tiny SACSoN-shaped policy checkpoint.

#![allow(dead_code)]

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;

use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, cpu_device};

/// The `selfi` binary under test.
pub fn selfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selfi"))
}

/// A fresh, empty `selfi-<prefix>-<name>-<pid>` in the temporary directory.
pub fn tmp(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-{prefix}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A loopback endpoint on a port that was free a moment ago.
pub fn free_endpoint() -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    format!("tcp/127.0.0.1:{port}")
}

/// A tiny (H = 16) SACSoN-shaped policy checkpoint at `path`.
pub fn tiny_checkpoint(path: &Path) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&cpu_device(), 5);
    policy.save(path, config.checkpoint_meta("sacson")).unwrap();
}
