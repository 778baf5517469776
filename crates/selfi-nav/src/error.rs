//! Errors of the navigation stack.

/// Everything that can go wrong when building or feeding the navigation stack.
///
/// Configuration errors name the offending field as `Struct.field`, so a
/// message read from a log points at the line of the config file to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavError {
    /// A configuration value is out of its valid range.
    #[error("invalid configuration: `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// Field path, e.g. `UnicycleConfig.substeps`.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// The topological map has fewer nodes than a closed route needs.
    #[error("topological map has {nodes} node(s); a closed route needs at least {min}")]
    MapTooSmall {
        /// Number of nodes found.
        nodes: usize,
        /// Minimum number of nodes.
        min: usize,
    },
    /// A pose stored in the map is not finite.
    #[error("topological map: {what} is not finite")]
    NonFiniteMapPose {
        /// Which pose, e.g. `node 3 pose`.
        what: String,
    },
    /// Goal images of the map do not all have the same size.
    #[error("topological map: node {index} goal image has size {size}, node 0 has {expected}")]
    InconsistentImageSize {
        /// Node index.
        index: usize,
        /// Its image size `H` (px).
        size: usize,
        /// Size of node 0's image (px).
        expected: usize,
    },
    /// Two marker records carry the same marker id.
    #[error("marker id {id} is recorded twice")]
    DuplicateMarker {
        /// The marker id.
        id: u32,
    },
    /// The mapping run did not end near its start, so the route is not a loop.
    #[error(
        "route is not closed: the last node is {gap:.2} m from the first (at most {max_gap:.2} m allowed)"
    )]
    RouteNotClosed {
        /// Distance from the last recorded node to node 0 (m).
        gap: f32,
        /// `MapRecorderConfig.max_closure_gap` (m).
        max_gap: f32,
    },
    /// The visual odometry rebooted while a map was being recorded from it.
    #[error(
        "visual odometry rebooted during the mapping run (session {from} -> {to}); the map frame would jump"
    )]
    OdometryRebootDuringMapping {
        /// Session before.
        from: u32,
        /// Session after.
        to: u32,
    },
}

/// Build an [`NavError::InvalidConfig`] unless `ok`.
pub(crate) fn check(
    ok: bool,
    field: &'static str,
    value: impl std::fmt::Display,
    reason: &'static str,
) -> Result<(), NavError> {
    if ok {
        Ok(())
    } else {
        Err(NavError::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        })
    }
}
