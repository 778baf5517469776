//! The HuRoN-sim on-disk format (version 1): names, capacities and the
//! tensor schema shared by the writer, the reader and the documentation
//! (`docs/formats/dataset.md`).
//!
//! A dataset is a directory with `manifest.json` and append-only chunk files
//! `chunk-000000.safetensors`, `chunk-000001.safetensors`, ... Each chunk holds
//! `N` consecutive rows ("steps"); every tensor's first dimension is `N`.
//! Row `t` is one control step of one episode: the state `s_t` the command
//! was chosen in (camera frame, estimates, ground truth before the step), the
//! command `a_t`, and what followed (events, reward, flags).

use safetensors::Dtype;

/// Format name, in the manifest and in every chunk's `__metadata__`.
pub const FORMAT_NAME: &str = "huron-sim";

/// Format version; a reader refuses files of another version.
pub const FORMAT_VERSION: u32 = 1;

/// Manifest file name inside a dataset directory.
pub const MANIFEST_FILE: &str = "manifest.json";

/// `P`: points per point cloud (live and reconstruction), padded (default: `256`).
pub const CLOUD_CAPACITY: usize = 256;

/// `K`: pedestrian tracks per row, the nearest first (default: `8`).
pub const TRACK_CAPACITY: usize = 8;

/// `M`: ground-truth pedestrians per row, the nearest first (default: `32`).
pub const PEDESTRIAN_CAPACITY: usize = 32;

/// Steps of a pedestrian track and of the robot's past poses (`8`).
pub const TRACK_LENGTH: usize = selfi_core::constants::TRACK_LENGTH;

/// Channels of a camera frame (front RGB + back RGB).
pub const FRAME_CHANNELS: usize = selfi_core::CameraFrame::CHANNELS;

/// File name of chunk `index`: `chunk-000042.safetensors`.
pub fn chunk_file_name(index: u32) -> String {
    format!("chunk-{index:06}.safetensors")
}

/// The chunk index of a file name written by [`chunk_file_name`].
pub fn parse_chunk_file_name(name: &str) -> Option<u32> {
    let digits = name.strip_prefix("chunk-")?.strip_suffix(".safetensors")?;
    if digits.len() != 6 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Element type of a tensor (little-endian on disk).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementType {
    /// Unsigned byte (pixels, flags, codes).
    U8,
    /// Signed 32-bit integer (indices, counts).
    I32,
    /// IEEE 754 single precision.
    F32,
}

impl ElementType {
    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Self::U8 => 1,
            Self::I32 | Self::F32 => 4,
        }
    }

    /// The safetensors dtype.
    pub fn dtype(self) -> Dtype {
        match self {
            Self::U8 => Dtype::U8,
            Self::I32 => Dtype::I32,
            Self::F32 => Dtype::F32,
        }
    }

    /// Name as in a safetensors header (`"U8"`, `"I32"`, `"F32"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::U8 => "U8",
            Self::I32 => "I32",
            Self::F32 => "F32",
        }
    }
}

/// One dimension of a tensor after the leading `N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// A fixed size.
    Fixed(usize),
    /// The camera size `H` of the dataset.
    Camera,
}

/// Schema entry of one tensor of a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TensorSpec {
    /// Tensor name in the chunk file.
    pub name: &'static str,
    /// Element type.
    pub element: ElementType,
    /// Dimensions after the leading `N`.
    pub dims: &'static [Dim],
    /// Unit of the values (`"m"`, `"rad"`, `"1"` for flags, ...).
    pub unit: &'static str,
    /// What the values are.
    pub doc: &'static str,
}

impl TensorSpec {
    /// Full shape `[N, dims...]` for `steps` rows and camera size `camera`.
    pub fn shape(&self, steps: usize, camera: usize) -> Vec<usize> {
        std::iter::once(steps)
            .chain(self.dims.iter().map(|d| match *d {
                Dim::Fixed(n) => n,
                Dim::Camera => camera,
            }))
            .collect()
    }

    /// Elements per row.
    pub fn row_len(&self, camera: usize) -> usize {
        self.shape(1, camera).iter().product()
    }
}

/// Bytes of one row in memory and in a chunk file (all tensors, camera size
/// `camera`): 30,035 bytes at `H = 64`, 103,763 at `H = 128`.
pub fn row_bytes(camera: usize) -> usize {
    TENSORS
        .iter()
        .map(|t| t.row_len(camera) * t.element.size())
        .sum()
}

const fn f(n: usize) -> Dim {
    Dim::Fixed(n)
}

const P: usize = CLOUD_CAPACITY;
const K: usize = TRACK_CAPACITY;
const M: usize = PEDESTRIAN_CAPACITY;
const L: usize = TRACK_LENGTH;

const fn spec(
    name: &'static str,
    element: ElementType,
    dims: &'static [Dim],
    unit: &'static str,
    doc: &'static str,
) -> TensorSpec {
    TensorSpec {
        name,
        element,
        dims,
        unit,
        doc,
    }
}

use ElementType::{F32, I32, U8};

/// Every tensor of a chunk, in documentation order (the file stores the
/// 4-byte types first, then the bytes, each group in this order).
pub const TENSORS: &[TensorSpec] = &[
    spec(
        "episode",
        I32,
        &[],
        "1",
        "episode id (dataset-wide, from 0)",
    ),
    spec(
        "step",
        I32,
        &[],
        "1",
        "control step index within the episode (from 0)",
    ),
    spec(
        "frame",
        U8,
        &[f(FRAME_CHANNELS), Dim::Camera, Dim::Camera],
        "1",
        "camera frame of s_t, CHW: channels 0-2 front half RGB, 3-5 back half RGB",
    ),
    spec(
        "action",
        F32,
        &[f(2)],
        "m/s, rad/s",
        "executed command a_t = (v, omega), exploration noise and teleoperation included",
    ),
    spec(
        "prev_action",
        F32,
        &[f(2)],
        "m/s, rad/s",
        "command executed at step t-1 ((0, 0) at step 0)",
    ),
    spec(
        "odom_pose",
        F32,
        &[f(3)],
        "m, m, rad",
        "visual-odometry pose (x, y, theta) in the odometry frame",
    ),
    spec(
        "odom_session",
        I32,
        &[],
        "1",
        "visual-odometry session (increments on every reboot)",
    ),
    spec(
        "pose_estimate",
        F32,
        &[f(3)],
        "m, m, rad",
        "localized pose estimate T (x, y, theta) in the map frame (VO + AR markers)",
    ),
    spec(
        "local_goal",
        F32,
        &[f(3)],
        "m, m, rad",
        "estimated local goal g = T^-1 T_g (x, y, theta) in the robot frame",
    ),
    spec(
        "goal_index",
        I32,
        &[],
        "1",
        "goal node index i_c + 1 of the topological map",
    ),
    spec(
        "local_goal_gt",
        F32,
        &[f(3)],
        "m, m, rad",
        "ground-truth local goal: goal node's true pose in the true robot frame",
    ),
    spec(
        "cloud",
        F32,
        &[f(P), f(2)],
        "m",
        "live point-cloud estimate (x, y), robot frame; rows past cloud_count are 0",
    ),
    spec(
        "cloud_count",
        I32,
        &[],
        "1",
        "valid points in cloud (0..=P)",
    ),
    spec(
        "recon_cloud",
        F32,
        &[f(P), f(2)],
        "m",
        "offline-reconstruction point cloud (x, y), robot frame; rows past recon_cloud_count are 0",
    ),
    spec(
        "recon_cloud_count",
        I32,
        &[],
        "1",
        "valid points in recon_cloud (0..=P)",
    ),
    spec(
        "ped_tracks",
        F32,
        &[f(K), f(L), f(2)],
        "m",
        "pedestrian tracks, nearest first: positions at t-7..t (oldest first) in the current robot frame",
    ),
    spec(
        "ped_track_valid",
        U8,
        &[f(K), f(L)],
        "1",
        "1 where the track slot holds a detection, 0 for padding",
    ),
    spec(
        "ped_track_id",
        I32,
        &[f(K)],
        "1",
        "detector track id; -1 for rows past ped_track_count",
    ),
    spec("ped_track_count", I32, &[], "1", "valid tracks (0..=K)"),
    spec(
        "robot_past",
        F32,
        &[f(L), f(3)],
        "m, m, rad",
        "robot poses at t-7..t (oldest first) in the current robot frame, from localization",
    ),
    spec(
        "reward",
        F32,
        &[],
        "1",
        "online reward r = progress + c_s + c_d",
    ),
    spec(
        "reward_progress",
        F32,
        &[],
        "m/s + rad^2/s",
        "v_vec . g_hat",
    ),
    spec(
        "reward_c_s",
        F32,
        &[],
        "1",
        "C_s: -C_c on collision, else -C_b on bumpy, else 0",
    ),
    spec(
        "reward_c_d",
        F32,
        &[],
        "1",
        "C_d: -C_h when d_h < 0.5 + r_r, else 0",
    ),
    spec("collision", U8, &[], "1", "bumper event during the step"),
    spec("bumpy", U8, &[], "1", "IMU bumpy event during the step"),
    spec(
        "d_h",
        F32,
        &[],
        "m",
        "estimated distance to the nearest detected pedestrian after the step; 0 when d_h_valid = 0",
    ),
    spec(
        "d_h_valid",
        U8,
        &[],
        "1",
        "1 when a pedestrian was detected after the step",
    ),
    spec(
        "terminated",
        U8,
        &[],
        "1",
        "MDP termination (always 0: the task is continuing)",
    ),
    spec(
        "truncated",
        U8,
        &[],
        "1",
        "no bootstrap from the next row: an intervention follows, or the episode ends",
    ),
    spec(
        "teleoperated",
        U8,
        &[],
        "1",
        "the step was driven by the scripted teleoperator (intervention)",
    ),
    spec(
        "intervention",
        U8,
        &[],
        "1",
        "intervention triggered at this step: 0 none, 1 collision (rule `every_contact` only), 2 stuck, 3 off route, 4 pedestrian contact, 5 stuck in contact (see `docs/evaluation-metrics.md`)",
    ),
    spec(
        "gt_pose",
        F32,
        &[f(3)],
        "m, m, rad",
        "ground truth: robot pose (x, y, theta) in the world frame at s_t",
    ),
    spec(
        "gt_velocity",
        F32,
        &[f(2)],
        "m/s, rad/s",
        "ground truth: measured body velocity (v, omega) at s_t",
    ),
    spec(
        "gt_pedestrians",
        F32,
        &[f(M), f(4)],
        "m, m/s",
        "ground truth: pedestrians (x, y, vx, vy) in the world frame at s_t, nearest first; padding 0",
    ),
    spec(
        "gt_pedestrian_count",
        I32,
        &[],
        "1",
        "valid rows of gt_pedestrians (0..=M)",
    ),
    spec(
        "gt_nearest_static",
        F32,
        &[],
        "m",
        "ground truth: robot centre to the nearest static surface at s_t (capped)",
    ),
];

/// The tensor table of `docs/formats/dataset.md`, generated from
/// [`TENSORS`] (a test checks that the document contains it verbatim).
pub fn schema_markdown_table() -> String {
    let mut out =
        String::from("| tensor | dtype | shape | unit | meaning |\n|---|---|---|---|---|\n");
    for t in TENSORS {
        let dims: Vec<String> = std::iter::once("N".to_string())
            .chain(t.dims.iter().map(|d| match *d {
                Dim::Fixed(n) => n.to_string(),
                Dim::Camera => "H".to_string(),
            }))
            .collect();
        out.push_str(&format!(
            "| `{}` | {} | [{}] | {} | {} |\n",
            t.name,
            t.element.name(),
            dims.join(", "),
            t.unit,
            t.doc
        ));
    }
    out
}

/// The schema entry of tensor `name`.
pub fn tensor_spec(name: &str) -> Option<&'static TensorSpec> {
    TENSORS.iter().find(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunk_names_round_trip() {
        assert_eq!(chunk_file_name(0), "chunk-000000.safetensors");
        assert_eq!(chunk_file_name(42), "chunk-000042.safetensors");
        assert_eq!(parse_chunk_file_name("chunk-000042.safetensors"), Some(42));
        assert_eq!(parse_chunk_file_name("chunk-42.safetensors"), None);
        assert_eq!(parse_chunk_file_name("chunk-000042.safetensors.tmp"), None);
    }

    #[test]
    fn the_format_document_holds_the_schema_table() {
        let doc = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/formats/dataset.md"),
        )
        .expect("docs/formats/dataset.md");
        let table = schema_markdown_table();
        assert!(
            doc.contains(&table),
            "docs/formats/dataset.md is out of date; its tensor table must read:\n{table}"
        );
    }

    #[test]
    fn schema_names_are_unique_and_shapes_follow_h() {
        for (i, t) in TENSORS.iter().enumerate() {
            assert!(
                TENSORS[..i].iter().all(|u| u.name != t.name),
                "{} twice",
                t.name
            );
        }
        let frame = tensor_spec("frame").unwrap();
        assert_eq!(frame.shape(5, 16), vec![5, 6, 16, 16]);
        assert_eq!(frame.row_len(16), 6 * 16 * 16);
        assert_eq!(
            tensor_spec("ped_tracks").unwrap().shape(3, 16),
            vec![3, 8, 8, 2]
        );
        assert_eq!(tensor_spec("reward").unwrap().shape(7, 16), vec![7]);
    }
}
