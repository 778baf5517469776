//! Checkpoints: safetensors files with named `f32` tensors and a metadata
//! header (SPEC S5, S11). Format: `docs/formats/checkpoint.md`.
//!
//! - **Tensor names** are the module paths under a group prefix:
//!   `encoder.conv0.weight`, `encoder.bn0.running_mean`, `actor.fc0.weight`,
//!   `critic.q1.fc4.bias`, ... (see [`CheckpointWriter::add_module`]). Linear
//!   weights are stored `[d_input, d_output]` (burn's layout, the transpose of
//!   PyTorch's), conv weights `[out, in, kh, kw]`.
//! - **Metadata** (string → string, in the safetensors `__metadata__`):
//!   `format = "selfi-checkpoint"`, `format_version`, `preset`, `input_size`,
//!   `method`, `actor_output`, `architecture` (JSON), `counters` (JSON object
//!   of step counters), `config` (JSON, the resolved run config),
//!   `param_ids` (JSON, tensor name → burn parameter id, so optimizer state
//!   keyed by id survives a resume) and `checksum` (FNV-1a 64 of all tensor
//!   names and bytes, hex).
//! - **Atomic**: written to a temporary sibling, fsynced, renamed over the
//!   target, then the directory is fsynced. A crash leaves the old file or the
//!   new one, never a mix.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::tensor::{Device, Tensor, TensorData};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use crate::actor::ActorOutput;
use crate::learn_error::LearnError;

/// Value of the `format` metadata key.
pub const CHECKPOINT_FORMAT: &str = "selfi-checkpoint";

/// Current `format_version`. Readers refuse a newer version.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;

/// The metadata header of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// Format version ([`CHECKPOINT_FORMAT_VERSION`] when written by this build).
    pub format_version: u32,
    /// Architecture preset name (`tiny`, `cpu`, `paper`, or `custom`).
    pub preset: String,
    /// Image size `H` of the encoder input.
    pub input_size: usize,
    /// Training method (`sacson`, `pose-only`, `td3bc`, `selfi`, `pednet`, ...).
    pub method: String,
    /// Sequence or single-action actor.
    pub actor_output: ActorOutput,
    /// The resolved network configs (JSON; e.g. a [`crate::policy::PolicyConfig`]).
    pub architecture: serde_json::Value,
    /// Step counters (e.g. `step`, `epoch`, `samples`).
    pub counters: BTreeMap<String, u64>,
    /// The resolved run configuration (JSON; `null` if none).
    pub config: serde_json::Value,
}

impl CheckpointMeta {
    /// A header for `method` with this architecture; no counters, no run config.
    pub fn new(
        preset: impl Into<String>,
        input_size: usize,
        method: impl Into<String>,
        actor_output: ActorOutput,
        architecture: serde_json::Value,
    ) -> Self {
        Self {
            format_version: CHECKPOINT_FORMAT_VERSION,
            preset: preset.into(),
            input_size,
            method: method.into(),
            actor_output,
            architecture,
            counters: BTreeMap::new(),
            config: serde_json::Value::Null,
        }
    }

    /// Sets a step counter.
    pub fn with_counter(mut self, name: impl Into<String>, value: u64) -> Self {
        self.counters.insert(name.into(), value);
        self
    }

    /// Sets the resolved run configuration.
    pub fn with_config(mut self, config: serde_json::Value) -> Self {
        self.config = config;
        self
    }

    /// `preset `cpu` (H = 64, sequence actor)` — how errors name an architecture.
    pub fn describe(&self) -> String {
        format!(
            "preset `{}` (H = {}, {} actor)",
            self.preset,
            self.input_size,
            self.actor_output.name()
        )
    }

    fn to_map(&self) -> HashMap<String, String> {
        let json = |v: &serde_json::Value| v.to_string();
        let mut m = HashMap::new();
        m.insert("format".into(), CHECKPOINT_FORMAT.into());
        m.insert("format_version".into(), self.format_version.to_string());
        m.insert("preset".into(), self.preset.clone());
        m.insert("input_size".into(), self.input_size.to_string());
        m.insert("method".into(), self.method.clone());
        m.insert("actor_output".into(), self.actor_output.name().into());
        m.insert("architecture".into(), json(&self.architecture));
        m.insert(
            "counters".into(),
            serde_json::to_string(&self.counters).unwrap_or_else(|_| "{}".into()),
        );
        m.insert("config".into(), json(&self.config));
        m
    }

    fn from_map(path: &Path, m: &HashMap<String, String>) -> Result<Self, LearnError> {
        let corrupt = |reason: String| LearnError::CorruptCheckpoint {
            path: path.to_path_buf(),
            reason,
        };
        let get = |key: &str| {
            m.get(key)
                .ok_or_else(|| corrupt(format!("metadata key `{key}` is missing")))
        };
        let format = get("format")?;
        if format != CHECKPOINT_FORMAT {
            return Err(corrupt(format!(
                "metadata `format` is `{format}`, not `{CHECKPOINT_FORMAT}`"
            )));
        }
        let format_version: u32 = get("format_version")?
            .parse()
            .map_err(|_| corrupt("metadata `format_version` is not an integer".into()))?;
        if format_version > CHECKPOINT_FORMAT_VERSION {
            return Err(corrupt(format!(
                "format version {format_version} is newer than this build reads ({CHECKPOINT_FORMAT_VERSION})"
            )));
        }
        let input_size = get("input_size")?
            .parse()
            .map_err(|_| corrupt("metadata `input_size` is not an integer".into()))?;
        let actor_output = match get("actor_output")?.as_str() {
            "sequence" => ActorOutput::Sequence,
            "single" => ActorOutput::Single,
            other => return Err(corrupt(format!("unknown actor_output `{other}`"))),
        };
        let json = |key: &str| -> Result<serde_json::Value, LearnError> {
            serde_json::from_str(get(key)?)
                .map_err(|e| corrupt(format!("metadata `{key}` is not JSON: {e}")))
        };
        let counters = serde_json::from_value(json("counters")?)
            .map_err(|e| corrupt(format!("metadata `counters`: {e}")))?;
        Ok(Self {
            format_version,
            preset: get("preset")?.clone(),
            input_size,
            method: get("method")?.clone(),
            actor_output,
            architecture: json("architecture")?,
            counters,
            config: json("config")?,
        })
    }
}

/// One stored tensor: shape and `f32` values (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct StoredTensor {
    /// Shape.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub values: Vec<f32>,
    /// burn parameter id when the tensor came from a module parameter.
    pub param_id: Option<u64>,
}

/// How tensor values are stored on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StorageDtype {
    /// IEEE single precision, exact (default; training checkpoints).
    #[default]
    F32,
    /// IEEE half precision: half the size, for shipped inference weights
    /// (`selfi export --f16`); values are rounded to nearest, and read back as
    /// `f32`.
    F16,
}

/// Collects modules and tensors, then writes one checkpoint atomically.
#[derive(Debug, Clone)]
pub struct CheckpointWriter {
    meta: CheckpointMeta,
    tensors: BTreeMap<String, StoredTensor>,
    dtype: StorageDtype,
}

impl CheckpointWriter {
    /// A writer with this header and no tensors.
    pub fn new(meta: CheckpointMeta) -> Self {
        Self {
            meta,
            tensors: BTreeMap::new(),
            dtype: StorageDtype::F32,
        }
    }

    /// Stores the values as `dtype` (default [`StorageDtype::F32`]).
    pub fn with_dtype(mut self, dtype: StorageDtype) -> Self {
        self.dtype = dtype;
        self
    }

    /// Adds every float tensor of `module` (parameters and batch-norm running
    /// statistics, synchronised first) as `{prefix}.{field}.{field}...`, e.g.
    /// `actor.fc0.weight`. `module` itself is not changed.
    ///
    /// # Panics
    ///
    /// If a name is already taken (two modules under one prefix).
    pub fn add_module<M: Module>(&mut self, prefix: &str, module: &M) -> &mut Self {
        let mut collector = Collector {
            path: vec![prefix.to_string()],
            out: Vec::new(),
        };
        // `valid()` folds pending batch-norm running-statistics updates into
        // their shared state (burn's `RunningState::value` can lag one update
        // behind) and gives plain tensors to read back.
        module.valid().visit(&mut collector);
        for (name, tensor) in collector.out {
            let previous = self.tensors.insert(name.clone(), tensor);
            assert!(previous.is_none(), "checkpoint tensor `{name}` added twice");
        }
        self
    }

    /// Adds a free tensor (e.g. optimizer state) under `name`.
    ///
    /// # Panics
    ///
    /// If `values.len()` does not match `shape`, or the name is taken.
    pub fn add_tensor(&mut self, name: &str, shape: Vec<usize>, values: Vec<f32>) -> &mut Self {
        assert_eq!(
            shape.iter().product::<usize>(),
            values.len(),
            "tensor `{name}`"
        );
        let previous = self.tensors.insert(
            name.to_string(),
            StoredTensor {
                shape,
                values,
                param_id: None,
            },
        );
        assert!(previous.is_none(), "checkpoint tensor `{name}` added twice");
        self
    }

    /// Names of the tensors added so far, sorted.
    pub fn tensor_names(&self) -> Vec<&str> {
        self.tensors.keys().map(String::as_str).collect()
    }

    /// The safetensors bytes of the checkpoint.
    ///
    /// # Errors
    ///
    /// [`LearnError::NonFinite`] if a module tensor (a weight or a batch-norm
    /// statistic; not the packed optimizer and counter words) holds NaN or an
    /// infinity: non-finite weights are never saved.
    pub fn to_bytes(&self) -> Result<Vec<u8>, LearnError> {
        if let Some(problem) = non_finite_modules(
            self.tensors
                .iter()
                .filter(|(_, t)| t.param_id.is_some())
                .map(|(n, t)| (n.as_str(), t.values.as_slice())),
        ) {
            return Err(LearnError::NonFinite {
                what: format!("refusing to save {}", self.meta.describe()),
                problem,
            });
        }
        let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = self
            .tensors
            .iter()
            .map(|(name, t)| {
                let raw: Vec<u8> = match self.dtype {
                    StorageDtype::F32 => t.values.iter().flat_map(|v| v.to_le_bytes()).collect(),
                    StorageDtype::F16 => t
                        .values
                        .iter()
                        .flat_map(|v| half::f16::from_f32(*v).to_le_bytes())
                        .collect(),
                };
                (name.clone(), t.shape.clone(), raw)
            })
            .collect();
        let dtype = match self.dtype {
            StorageDtype::F32 => Dtype::F32,
            StorageDtype::F16 => Dtype::F16,
        };
        let mut meta = self.meta.to_map();
        let ids: BTreeMap<&str, String> = self
            .tensors
            .iter()
            .filter_map(|(n, t)| t.param_id.map(|id| (n.as_str(), id.to_string())))
            .collect();
        meta.insert(
            "param_ids".into(),
            serde_json::to_string(&ids).unwrap_or_else(|_| "{}".into()),
        );
        meta.insert(
            "checksum".into(),
            format!(
                "{:016x}",
                checksum(bytes.iter().map(|(n, _, b)| (n.as_str(), b.as_slice())))
            ),
        );
        let views = bytes
            .iter()
            .map(|(name, shape, raw)| {
                TensorView::new(dtype, shape.clone(), raw).map(|v| (name.clone(), v))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| LearnError::InvalidConfig(format!("checkpoint tensor: {e}")))?;
        safetensors::serialize(views, Some(meta))
            .map_err(|e| LearnError::InvalidConfig(format!("checkpoint serialisation: {e}")))
    }

    /// Writes the checkpoint to `path` atomically (temp + fsync + rename).
    ///
    /// # Errors
    ///
    /// [`LearnError::Io`] on any file-system failure (the target is untouched).
    pub fn write(&self, path: &Path) -> Result<(), LearnError> {
        write_atomic(path, &self.to_bytes()?)
    }
}

/// A checkpoint read from disk.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    path: PathBuf,
    meta: CheckpointMeta,
    tensors: BTreeMap<String, StoredTensor>,
}

impl Checkpoint {
    /// Reads and verifies a checkpoint (header, metadata, checksum).
    ///
    /// # Errors
    ///
    /// [`LearnError::Io`] if the file cannot be read,
    /// [`LearnError::CorruptCheckpoint`] if it is truncated, not safetensors,
    /// not a SELFI checkpoint, or its checksum does not match.
    pub fn read(path: &Path) -> Result<Self, LearnError> {
        let bytes = std::fs::read(path).map_err(|e| LearnError::io(path, e))?;
        Self::from_bytes(path, &bytes)
    }

    /// Parses checkpoint bytes; `path` is only used in error messages.
    ///
    /// # Errors
    ///
    /// As [`Checkpoint::read`].
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self, LearnError> {
        let corrupt = |reason: String| LearnError::CorruptCheckpoint {
            path: path.to_path_buf(),
            reason,
        };
        let (st, map) = parse_safetensors(bytes, corrupt)?;
        let map =
            map.ok_or_else(|| corrupt("no metadata header (not a SELFI checkpoint?)".into()))?;
        let meta = CheckpointMeta::from_map(path, &map)?;
        let ids: BTreeMap<String, String> = match map.get("param_ids") {
            Some(s) => serde_json::from_str(s)
                .map_err(|e| corrupt(format!("metadata `param_ids`: {e}")))?,
            None => BTreeMap::new(),
        };
        let mut named: Vec<(String, TensorView<'_>)> = st.tensors();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let expected_sum = map
            .get("checksum")
            .ok_or_else(|| corrupt("metadata key `checksum` is missing".into()))?;
        let actual_sum = format!(
            "{:016x}",
            checksum(named.iter().map(|(n, v)| (n.as_str(), v.data())))
        );
        if *expected_sum != actual_sum {
            return Err(corrupt(format!(
                "checksum mismatch (header {expected_sum}, data {actual_sum}): the file is damaged"
            )));
        }
        let mut tensors = BTreeMap::new();
        for (name, view) in named {
            let values = match view.dtype() {
                Dtype::F32 => view
                    .data()
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
                Dtype::F16 => view
                    .data()
                    .chunks_exact(2)
                    .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
                    .collect(),
                other => {
                    return Err(corrupt(format!(
                        "tensor `{name}` is {other:?}, expected F32 or F16"
                    )));
                }
            };
            let param_id = ids.get(&name).and_then(|s| s.parse().ok());
            tensors.insert(
                name,
                StoredTensor {
                    shape: view.shape().to_vec(),
                    values,
                    param_id,
                },
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            meta,
            tensors,
        })
    }

    /// Where it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The metadata header.
    pub fn meta(&self) -> &CheckpointMeta {
        &self.meta
    }

    /// A stored tensor by name.
    pub fn tensor(&self, name: &str) -> Option<&StoredTensor> {
        self.tensors.get(name)
    }

    /// All tensor names, sorted.
    pub fn tensor_names(&self) -> Vec<&str> {
        self.tensors.keys().map(String::as_str).collect()
    }

    /// A writer with this checkpoint's header and the tensors under the
    /// `groups` prefixes only (e.g. `["encoder", "actor"]` drops optimizer
    /// state), stored as `dtype`: how `selfi export` makes a small inference
    /// checkpoint.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming a group that has no tensor.
    pub fn export(
        &self,
        groups: &[&str],
        dtype: StorageDtype,
    ) -> Result<CheckpointWriter, LearnError> {
        if let Some(missing) = groups.iter().find(|g| !self.has_group(g)) {
            return Err(LearnError::InvalidConfig(format!(
                "checkpoint {} has no tensors under `{missing}.` (it has: {})",
                self.path.display(),
                self.groups().join(", ")
            )));
        }
        let mut writer = CheckpointWriter::new(self.meta.clone()).with_dtype(dtype);
        for (name, tensor) in &self.tensors {
            if groups
                .iter()
                .any(|g| name.strip_prefix(g).is_some_and(|r| r.starts_with('.')))
            {
                writer.tensors.insert(name.clone(), tensor.clone());
            }
        }
        Ok(writer)
    }

    /// The distinct first components of the tensor names (`actor`, `encoder`, ...).
    pub fn groups(&self) -> Vec<&str> {
        let mut groups: Vec<&str> = self
            .tensors
            .keys()
            .filter_map(|k| k.split('.').next())
            .collect();
        groups.dedup();
        groups
    }

    /// Whether any tensor lives under `prefix.`.
    pub fn has_group(&self, prefix: &str) -> bool {
        let dotted = format!("{prefix}.");
        self.tensors.keys().any(|k| k.starts_with(&dotted))
    }

    /// Refuses the checkpoint unless its preset, input size and actor output
    /// are `expected`'s and, when `expected.architecture` is not `null`, its
    /// architecture JSON is equal too (the error names both).
    ///
    /// # Errors
    ///
    /// [`LearnError::CheckpointMismatch`].
    pub fn expect_architecture(&self, expected: &CheckpointMeta) -> Result<(), LearnError> {
        let same = self.meta.preset == expected.preset
            && self.meta.input_size == expected.input_size
            && self.meta.actor_output == expected.actor_output
            && (expected.architecture.is_null() || self.meta.architecture == expected.architecture);
        if same {
            return Ok(());
        }
        let mut found = self.meta.describe();
        let mut wanted = expected.describe();
        if found == wanted {
            found.push_str(" with a different layout");
            wanted.push_str(" with the layout of this build");
        }
        Err(LearnError::CheckpointMismatch {
            path: self.path.clone(),
            expected: wanted,
            found,
        })
    }

    /// Loads the tensors under `prefix` into `module` (which must have the
    /// same structure), restoring the stored parameter ids. Device and
    /// gradient settings of `module` are kept.
    ///
    /// # Errors
    ///
    /// [`LearnError::CheckpointMismatch`] if a tensor is missing, has another
    /// shape, or the checkpoint has tensors under `prefix` the module lacks.
    pub fn load_module<M: Module>(&self, prefix: &str, module: M) -> Result<M, LearnError> {
        let mut loader = Loader {
            checkpoint: self,
            path: vec![prefix.to_string()],
            used: Vec::new(),
            problems: Vec::new(),
        };
        let module = module.map(&mut loader);
        if let Some(problem) = non_finite_modules(loader.used.iter().filter_map(|name| {
            self.tensors
                .get(name)
                .map(|t| (name.as_str(), t.values.as_slice()))
        })) {
            return Err(LearnError::CorruptCheckpoint {
                path: self.path.clone(),
                reason: format!(
                    "{problem}: the run that wrote it diverged; use an earlier checkpoint"
                ),
            });
        }
        let dotted = format!("{prefix}.");
        let mut problems = loader.problems;
        for name in self.tensors.keys() {
            if name.starts_with(&dotted) && !loader.used.contains(name) {
                problems.push(format!("unexpected tensor `{name}`"));
            }
        }
        if problems.is_empty() {
            return Ok(module);
        }
        let shown: Vec<&str> = problems.iter().take(5).map(String::as_str).collect();
        Err(LearnError::CheckpointMismatch {
            path: self.path.clone(),
            expected: format!("the `{prefix}` module of this build"),
            found: format!(
                "{} ({} problem(s): {}{})",
                self.meta.describe(),
                problems.len(),
                shown.join("; "),
                if problems.len() > shown.len() {
                    "; ..."
                } else {
                    ""
                }
            ),
        })
    }
}

struct Collector {
    path: Vec<String>,
    out: Vec<(String, StoredTensor)>,
}

impl ModuleVisitor for Collector {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let data = param.val().into_data();
        let shape = data.shape().to_vec();
        let values = data
            .convert::<f32>()
            .try_to_vec::<f32>()
            .expect("f32 tensor data");
        self.out.push((
            self.path.join("."),
            StoredTensor {
                shape,
                values,
                param_id: Some(param.id.val()),
            },
        ));
    }
}

struct Loader<'a> {
    checkpoint: &'a Checkpoint,
    path: Vec<String>,
    used: Vec<String>,
    problems: Vec<String>,
}

impl ModuleMapper for Loader<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let name = self.path.join(".");
        let Some(stored) = self.checkpoint.tensors.get(&name) else {
            self.problems.push(format!("missing tensor `{name}`"));
            return param;
        };
        self.used.push(name.clone());
        let shape = param.lazy_shape().to_vec();
        if stored.shape != shape {
            self.problems.push(format!(
                "tensor `{name}` is {:?} in the file, {:?} in the module",
                stored.shape, shape
            ));
            return param;
        }
        let device: Device = param.lazy_device();
        let tensor = Tensor::<D>::from_data(
            TensorData::new(stored.values.clone(), stored.shape.clone()),
            &device,
        );
        let id = stored.param_id.map_or(param.id, ParamId::from);
        param.transform_for_load(tensor, id)
    }
}

/// `None` if every value of every `(name, values)` is finite; otherwise which
/// tensors hold NaN or infinities, and how many values (at most three named).
fn non_finite_modules<'a>(
    tensors: impl IntoIterator<Item = (&'a str, &'a [f32])>,
) -> Option<String> {
    let bad: Vec<(&str, usize)> = tensors
        .into_iter()
        .filter_map(|(name, values)| {
            let n = values.iter().filter(|v| !v.is_finite()).count();
            (n > 0).then_some((name, n))
        })
        .collect();
    if bad.is_empty() {
        return None;
    }
    let shown: Vec<String> = bad
        .iter()
        .take(3)
        .map(|(name, n)| format!("`{name}` ({n} values)"))
        .collect();
    let more = if bad.len() > 3 {
        format!(" and {} more tensor(s)", bad.len() - 3)
    } else {
        String::new()
    };
    Some(format!(
        "non-finite weights (NaN or infinity) in {}{more}",
        shown.join(", ")
    ))
}

/// The tensors of safetensors `bytes` and their `__metadata__` (`None` if
/// there is none); `corrupt` turns the reason an unreadable file gives into
/// the caller's error (checkpoints, replay files).
pub(crate) fn parse_safetensors(
    bytes: &[u8],
    corrupt: impl Fn(String) -> LearnError,
) -> Result<(SafeTensors<'_>, Option<HashMap<String, String>>), LearnError> {
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| corrupt(unreadable(&e)))?;
    let st = SafeTensors::deserialize(bytes).map_err(|e| corrupt(unreadable(&e)))?;
    Ok((st, header.metadata().clone()))
}

/// Why safetensors could not read a file, in the user's terms (the crate's
/// own messages name its internal types, e.g. `expected struct HashMetadata`).
fn unreadable(e: &safetensors::SafeTensorError) -> String {
    use safetensors::SafeTensorError as E;
    let what = match e {
        E::HeaderTooSmall | E::InvalidHeaderLength | E::MetadataIncompleteBuffer => {
            "it is truncated or not a safetensors file".to_string()
        }
        E::HeaderTooLarge => "its header length is implausibly large".to_string(),
        E::InvalidHeader(_) => "its header is not UTF-8 JSON (not a safetensors file?)".to_string(),
        E::InvalidHeaderDeserialization(inner) => format!(
            "its JSON header does not have the safetensors layout (tensors with `dtype`, `shape`, \
             `data_offsets`, and an optional `__metadata__` of string values): {}",
            inner
                .to_string()
                .replace("struct HashMetadata", "the header object")
        ),
        other => other.to_string(),
    };
    format!("not a readable safetensors file: {what}")
}

/// FNV-1a 64 over `name bytes, 0, data bytes` of each tensor, in name order
/// (the `checksum` of checkpoints and of replay files).
pub(crate) fn checksum<'a>(tensors: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> u64 {
    let mut tensors: Vec<(&str, &[u8])> = tensors.into_iter().collect();
    tensors.sort_by(|a, b| a.0.cmp(b.0));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for (name, data) in tensors {
        feed(name.as_bytes());
        feed(&[0]);
        feed(data);
    }
    h
}

/// Writes `bytes` to `path` atomically: temp sibling, fsync, rename, fsync dir.
///
/// # Errors
///
/// [`LearnError::Io`]; the temporary file is removed on failure.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LearnError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| {
            LearnError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
            )
        })?
        .to_string_lossy()
        .into_owned();
    // Unique per process and call, so concurrent writers never share a temp file.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{file_name}.tmp-{}-{n}", std::process::id()));
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        // Persist the rename itself (best effort where directories cannot be opened).
        if let Ok(d) = File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    result.map_err(|e: std::io::Error| {
        let _ = std::fs::remove_file(&tmp);
        LearnError::io(path, e)
    })
}
