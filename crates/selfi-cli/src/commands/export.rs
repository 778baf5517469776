//! `selfi export`: a small inference copy of a checkpoint — the tensor
//! groups a controller needs (by default `encoder` and `actor`, without the
//! optimizer state), optionally in half precision. This is how the
//! checkpoint the demo ships is made (see `assets/README.md`).

use anyhow::{Context, Result, bail};
use selfi_learn::{Checkpoint, StorageDtype};

use crate::cli::ExportArgs;

/// `selfi export`.
pub fn run(args: ExportArgs) -> Result<()> {
    if args.checkpoint == args.out {
        bail!(
            "--out {} is the input checkpoint: write the export to another file",
            args.out.display()
        );
    }
    let checkpoint = Checkpoint::read(&args.checkpoint)
        .with_context(|| format!("reading {}", args.checkpoint.display()))?;
    let groups: Vec<&str> = args.groups.iter().map(String::as_str).collect();
    let dtype = if args.f16 {
        StorageDtype::F16
    } else {
        StorageDtype::F32
    };
    checkpoint
        .export(&groups, dtype)?
        .write(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let size = |p: &std::path::Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    println!(
        "{} -> {} ({} groups: {}, {:?}): {:.2} MiB -> {:.2} MiB",
        args.checkpoint.display(),
        args.out.display(),
        groups.len(),
        groups.join(", "),
        dtype,
        size(&args.checkpoint) as f64 / 1048576.0,
        size(&args.out) as f64 / 1048576.0,
    );
    Ok(())
}
