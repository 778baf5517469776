//! The tensors of each message kind (names, dtypes, shapes), the builder
//! that writes them and the reader that checks a received buffer against
//! them. The tables are the ones of `docs/formats/messages.md`.
//!
//! `F` = feature size, `P` = cloud points, `K` = pedestrian tracks, `N` =
//! bytes of the actor blob (free dimensions, bounded by the validation
//! behind the decoder); `H = 8` plan steps and `L = 8` track steps are
//! fixed. A shape `[]` is a scalar.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, SafeTensors};

use crate::wire_limits::HEADER_PREFIX_BYTES;
use selfi_core::constants::{HORIZON, TRACK_LENGTH};

use crate::buffer_writer::write_buffer;
use crate::checksum::ChecksumTensor;
use crate::excerpt::excerpt;
use crate::header_integers::check_header_integers;
use crate::message_kind::MessageKind;
use crate::wire_error::{WireError, safetensors_error};

/// One dimension of a tensor's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// Exactly this size.
    Fixed(usize),
    /// Any size (a free dimension such as `F` or `P`).
    Free,
}

/// One tensor of a message layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TensorSpec {
    /// Tensor name.
    pub name: &'static str,
    /// Stored dtype (little-endian).
    pub dtype: Dtype,
    /// Shape.
    pub shape: &'static [Dim],
    /// The shape as the docs write it (`[F]`, `[8, 2]`, `[]`).
    pub shape_doc: &'static str,
}

const fn spec(
    name: &'static str,
    dtype: Dtype,
    shape: &'static [Dim],
    shape_doc: &'static str,
) -> TensorSpec {
    TensorSpec {
        name,
        dtype,
        shape,
        shape_doc,
    }
}

const H: Dim = Dim::Fixed(HORIZON);
const L: Dim = Dim::Fixed(TRACK_LENGTH);

/// Tensors of a `transition` (the robot id is metadata `robot_id`).
pub const TRANSITION: &[TensorSpec] = &[
    spec("features", Dtype::F32, &[Dim::Free], "[F]"),
    spec("next_features", Dtype::F32, &[Dim::Free], "[F]"),
    spec("prev_action", Dtype::F32, &[Dim::Fixed(2)], "[2]"),
    spec("plan", Dtype::F32, &[H, Dim::Fixed(2)], "[8, 2]"),
    spec("reward", Dtype::F32, &[], "[]"),
    spec("flags", Dtype::U8, &[Dim::Fixed(4)], "[4]"),
    spec("episode", Dtype::U64, &[], "[]"),
    spec("step", Dtype::U64, &[], "[]"),
    spec("goal_pose", Dtype::F32, &[Dim::Fixed(3)], "[3]"),
    spec("robot_past", Dtype::F32, &[L, Dim::Fixed(3)], "[8, 3]"),
    spec("objective_prev_action", Dtype::F32, &[Dim::Fixed(2)], "[2]"),
    spec("cloud", Dtype::F32, &[Dim::Free, Dim::Fixed(2)], "[P, 2]"),
    spec(
        "ped_tracks",
        Dtype::F32,
        &[Dim::Free, L, Dim::Fixed(2)],
        "[K, 8, 2]",
    ),
];

/// Tensors of a `robot_status` (robot id and actor version are metadata).
pub const ROBOT_STATUS: &[TensorSpec] = &[
    spec("steps", Dtype::U64, &[], "[]"),
    spec("laps", Dtype::U32, &[], "[]"),
    spec("interventions", Dtype::U32, &[], "[]"),
    spec("robot_time", Dtype::F32, &[], "[]"),
    spec("finished", Dtype::U8, &[], "[]"),
];

/// Tensors of `actor_weights` (the version is metadata `policy_version`).
pub const ACTOR_WEIGHTS: &[TensorSpec] = &[
    spec("learner_step", Dtype::U64, &[], "[]"),
    spec("actor", Dtype::U8, &[Dim::Free], "[N]"),
];

/// Tensors of a `learner_status` (`latest_version` is metadata `policy_version`).
pub const LEARNER_STATUS: &[TensorSpec] = &[
    spec("processed_steps", Dtype::U64, &[], "[]"),
    spec("updates", Dtype::U64, &[], "[]"),
];

/// Tensors of a `transition_ack` (the robot addressed is metadata
/// `robot_id`, the learner's newest version `policy_version`).
pub const TRANSITION_ACK: &[TensorSpec] = &[
    spec("next_transition", Dtype::U64, &[], "[]"),
    spec("durable_transition", Dtype::U64, &[], "[]"),
    spec("next_status", Dtype::U64, &[], "[]"),
    spec("incarnation", Dtype::U64, &[], "[]"),
    spec("resend", Dtype::U8, &[], "[]"),
];

/// The layout of `kind`.
pub fn layout(kind: MessageKind) -> &'static [TensorSpec] {
    match kind {
        MessageKind::TransitionAck => TRANSITION_ACK,
        MessageKind::Transition => TRANSITION,
        MessageKind::RobotStatus => ROBOT_STATUS,
        MessageKind::ActorWeights => ACTOR_WEIGHTS,
        MessageKind::LearnerStatus => LEARNER_STATUS,
    }
}

/// Tensors being written for one message.
#[derive(Debug, Default)]
pub(crate) struct TensorSet {
    tensors: Vec<(&'static str, Dtype, Vec<usize>, Vec<u8>)>,
}

impl TensorSet {
    pub(crate) fn f32s(
        &mut self,
        name: &'static str,
        shape: Vec<usize>,
        values: impl IntoIterator<Item = f32>,
    ) {
        let data = values.into_iter().flat_map(f32::to_le_bytes).collect();
        self.tensors.push((name, Dtype::F32, shape, data));
    }

    pub(crate) fn f32(&mut self, name: &'static str, value: f32) {
        self.f32s(name, vec![], [value]);
    }

    pub(crate) fn u64(&mut self, name: &'static str, value: u64) {
        let data = value.to_le_bytes().to_vec();
        self.tensors.push((name, Dtype::U64, vec![], data));
    }

    pub(crate) fn u32(&mut self, name: &'static str, value: u32) {
        let data = value.to_le_bytes().to_vec();
        self.tensors.push((name, Dtype::U32, vec![], data));
    }

    pub(crate) fn u8s(&mut self, name: &'static str, shape: Vec<usize>, bytes: Vec<u8>) {
        self.tensors.push((name, Dtype::U8, shape, bytes));
    }

    /// The tensors as the checksum sees them.
    pub(crate) fn checksum_view(&self) -> Vec<ChecksumTensor<'_>> {
        self.tensors
            .iter()
            .map(|(name, dtype, shape, data)| ChecksumTensor {
                name,
                dtype: *dtype,
                shape,
                data,
            })
            .collect()
    }

    /// One safetensors buffer with these tensors and `metadata`
    /// ([`write_buffer`]: the same bytes for the same message).
    pub(crate) fn serialize(
        &self,
        metadata: &HashMap<String, String>,
    ) -> Result<Vec<u8>, WireError> {
        write_buffer(&self.checksum_view(), metadata)
    }
}

/// One tensor of a received buffer.
#[derive(Debug, Clone)]
pub(crate) struct RawTensor<'a> {
    pub(crate) name: String,
    pub(crate) dtype: Dtype,
    pub(crate) shape: Vec<usize>,
    pub(crate) data: &'a [u8],
}

impl RawTensor<'_> {
    pub(crate) fn checksum_view(&self) -> ChecksumTensor<'_> {
        ChecksumTensor {
            name: &self.name,
            dtype: self.dtype,
            shape: &self.shape,
            data: self.data,
        }
    }
}

/// A parsed safetensors buffer: its metadata and its tensors.
#[derive(Debug)]
pub(crate) struct RawBuffer<'a> {
    pub(crate) metadata: HashMap<String, String>,
    pub(crate) tensors: Vec<RawTensor<'a>>,
}

/// Parses a buffer that has passed [`crate::WireLimits::check_frame`]: no
/// integer in its header may exceed the buffer's length
/// ([`check_header_integers`]), then safetensors checks the offsets, sizes
/// and that the data fills the buffer.
pub(crate) fn parse(bytes: &[u8]) -> Result<RawBuffer<'_>, WireError> {
    let declared = bytes
        .first_chunk::<HEADER_PREFIX_BYTES>()
        .map_or(0, |prefix| u64::from_le_bytes(*prefix));
    let header = usize::try_from(declared)
        .ok()
        .and_then(|n| bytes.get(HEADER_PREFIX_BYTES..)?.get(..n))
        .unwrap_or_default();
    check_header_integers(header, bytes.len())?;
    let (n, header) = SafeTensors::read_metadata(bytes).map_err(|e| safetensors_error(&e))?;
    let data = bytes
        .get(HEADER_PREFIX_BYTES.saturating_add(n)..)
        .unwrap_or_default();
    let mut tensors = Vec::new();
    for (name, info) in header.tensors() {
        let (start, end) = info.data_offsets;
        let Some(slice) = data.get(start..end) else {
            return Err(WireError::Safetensors {
                reason: format!("tensor `{}` lies outside the buffer", excerpt(&name)),
            });
        };
        tensors.push(RawTensor {
            name,
            dtype: info.dtype,
            shape: info.shape.clone(),
            data: slice,
        });
    }
    Ok(RawBuffer {
        metadata: header.metadata().clone().unwrap_or_default(),
        tensors,
    })
}

/// A received buffer's tensors, checked against a layout: exactly the
/// layout's names, each with its dtype and shape, every float finite.
#[derive(Debug)]
pub(crate) struct TensorReader<'a> {
    kind: MessageKind,
    tensors: HashMap<String, RawTensor<'a>>,
}

impl<'a> TensorReader<'a> {
    /// Checks `tensors` against the layout of `kind`.
    pub(crate) fn new(kind: MessageKind, tensors: Vec<RawTensor<'a>>) -> Result<Self, WireError> {
        let specs = layout(kind);
        let mut names: Vec<&str> = tensors.iter().map(|t| t.name.as_str()).collect();
        names.sort_unstable();
        if let Some(extra) = names.iter().find(|n| !specs.iter().any(|s| s.name == **n)) {
            return Err(WireError::UnexpectedTensor {
                tensor: excerpt(extra),
                kind: kind.name(),
            });
        }
        let tensors: HashMap<String, RawTensor<'a>> =
            tensors.into_iter().map(|t| (t.name.clone(), t)).collect();
        for s in specs {
            let Some(view) = tensors.get(s.name) else {
                return Err(WireError::MissingTensor {
                    tensor: s.name,
                    kind: kind.name(),
                });
            };
            if view.dtype != s.dtype {
                return Err(WireError::WrongDtype {
                    tensor: s.name,
                    found: view.dtype.to_string(),
                    expected: dtype_name(s.dtype),
                });
            }
            let shape = &view.shape;
            let fits = shape.len() == s.shape.len()
                && shape.iter().zip(s.shape).all(|(&n, d)| match d {
                    Dim::Fixed(m) => n == *m,
                    Dim::Free => true,
                });
            if !fits {
                return Err(WireError::WrongShape {
                    tensor: s.name,
                    found: shape.to_vec(),
                    expected: s.shape_doc,
                });
            }
            if s.dtype == Dtype::F32 && !f32s(view.data).all(f32::is_finite) {
                return Err(WireError::NonFinite { tensor: s.name });
            }
        }
        Ok(Self { kind, tensors })
    }

    fn view(&self, name: &'static str) -> Result<&RawTensor<'a>, WireError> {
        self.tensors.get(name).ok_or(WireError::MissingTensor {
            tensor: name,
            kind: self.kind.name(),
        })
    }

    fn shape_error(&self, name: &'static str) -> WireError {
        let (found, expected) = match self.tensors.get(name) {
            Some(v) => (v.shape.clone(), ""),
            None => (vec![], ""),
        };
        let expected = layout(self.kind)
            .iter()
            .find(|s| s.name == name)
            .map_or(expected, |s| s.shape_doc);
        WireError::WrongShape {
            tensor: name,
            found,
            expected,
        }
    }

    /// The values of an `F32` tensor, row-major.
    pub(crate) fn f32s(&self, name: &'static str) -> Result<Vec<f32>, WireError> {
        Ok(f32s(self.view(name)?.data).collect())
    }

    /// An `F32` tensor of exactly `N` values.
    pub(crate) fn f32_array<const N: usize>(
        &self,
        name: &'static str,
    ) -> Result<[f32; N], WireError> {
        self.f32s(name)?
            .try_into()
            .map_err(|_| self.shape_error(name))
    }

    /// An `F32` tensor of shape `[R, C]`.
    pub(crate) fn f32_matrix<const R: usize, const C: usize>(
        &self,
        name: &'static str,
    ) -> Result<[[f32; C]; R], WireError> {
        rows(&self.f32s(name)?).ok_or_else(|| self.shape_error(name))
    }

    /// An `F32` tensor of shape `[n, R, C]`, as `n` matrices.
    pub(crate) fn f32_matrices<const R: usize, const C: usize>(
        &self,
        name: &'static str,
    ) -> Result<Vec<[[f32; C]; R]>, WireError> {
        let values = self.f32s(name)?;
        if R * C == 0 || values.len() % (R * C) != 0 {
            return Err(self.shape_error(name));
        }
        values
            .chunks_exact(R * C)
            .map(|m| rows(m).ok_or_else(|| self.shape_error(name)))
            .collect()
    }

    /// An `F32` scalar.
    pub(crate) fn f32(&self, name: &'static str) -> Result<f32, WireError> {
        let [v] = self.f32_array::<1>(name)?;
        Ok(v)
    }

    /// A `U64` scalar.
    pub(crate) fn u64(&self, name: &'static str) -> Result<u64, WireError> {
        let bytes = self.view(name)?.data;
        let b: [u8; 8] = bytes.try_into().map_err(|_| self.shape_error(name))?;
        Ok(u64::from_le_bytes(b))
    }

    /// A `U32` scalar.
    pub(crate) fn u32(&self, name: &'static str) -> Result<u32, WireError> {
        let bytes = self.view(name)?.data;
        let b: [u8; 4] = bytes.try_into().map_err(|_| self.shape_error(name))?;
        Ok(u32::from_le_bytes(b))
    }

    /// The bytes of a `U8` tensor.
    pub(crate) fn u8s(&self, name: &'static str) -> Result<&'a [u8], WireError> {
        Ok(self.view(name)?.data)
    }

    /// A `U8` tensor of `N` flags, each 0 or 1.
    pub(crate) fn flags<const N: usize>(&self, name: &'static str) -> Result<[bool; N], WireError> {
        let bytes: [u8; N] = self
            .u8s(name)?
            .try_into()
            .map_err(|_| self.shape_error(name))?;
        let mut flags = [false; N];
        for (index, (&value, flag)) in bytes.iter().zip(&mut flags).enumerate() {
            *flag = match value {
                0 => false,
                1 => true,
                _ => {
                    return Err(WireError::BadFlag {
                        tensor: name,
                        index,
                        value,
                    });
                }
            };
        }
        Ok(flags)
    }
}

/// `F32` little-endian values of `data` (a trailing partial value is ignored;
/// the layout check has made sure there is none).
fn f32s(data: &[u8]) -> impl Iterator<Item = f32> + '_ {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// `R x C` row-major values as rows; `None` if there are not exactly `R * C`.
fn rows<const R: usize, const C: usize>(values: &[f32]) -> Option<[[f32; C]; R]> {
    if values.len() != R * C {
        return None;
    }
    Some(std::array::from_fn(|r| {
        std::array::from_fn(|c| values[r * C + c])
    }))
}

/// The safetensors name of a dtype this format uses.
fn dtype_name(dtype: Dtype) -> &'static str {
    match dtype {
        Dtype::F32 => "F32",
        Dtype::U8 => "U8",
        Dtype::U32 => "U32",
        Dtype::U64 => "U64",
        _ => "another dtype",
    }
}
