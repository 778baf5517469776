//! SELFI updates per second at batch 76 with cached features (SPEC S14), on
//! the `cpu` preset (and `tiny` for scale), with a realistic `J`: 256 cloud
//! points and 8 pedestrians per sample through a frozen PedNet. The exact
//! shapes (for the PyTorch side-by-side) are in the docs of
//! `selfi_learn::learn_bench::selfi_update_setup`. One thread (the Flex
//! backend runs on the calling thread).
//!
//! Run: `cargo bench -p selfi-learn --bench selfi_update`
//!
//! Each sample is two updates (a critic-only one and one with the delayed
//! actor step), counted as two items, so divan's throughput is updates/s.

use divan::Bencher;
use selfi_learn::online::{Method, Transition};
use selfi_learn::{NetworkPreset, cpu_device, learn_bench::selfi_update_setup};

fn main() {
    divan::main();
}

#[divan::bench(args = [NetworkPreset::Tiny, NetworkPreset::Cpu], sample_count = 20)]
fn selfi_update_batch76(bencher: Bencher, preset: NetworkPreset) {
    let (mut selfi, transitions) = selfi_update_setup(preset, &cpu_device()).unwrap();
    let batch: Vec<&Transition> = transitions.iter().collect();
    // Warm-up: one update of each kind.
    selfi.update(&batch).unwrap();
    selfi.update(&batch).unwrap();
    bencher
        .counter(divan::counter::ItemsCount::new(2usize))
        .bench_local(|| {
            selfi.update(&batch).unwrap();
            selfi.update(&batch).unwrap()
        });
}
