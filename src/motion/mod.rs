//! Handle motion: the representation, 6D rotations, best-fit rigid transforms, `drive` / `fit`, metrics,
//! and the finishing passes (joints, temporal filter, steps, planted feet).

pub mod adapt;
pub mod articulate;
pub mod canonical;
pub mod chains;
pub mod drive;
pub mod feet;
pub mod handle_motion;
pub mod lock;
pub mod metrics;
pub mod rotation;
pub mod smooth;
pub mod steps;

pub use articulate::Articulation;
pub use chains::Chain;
pub use drive::{FitOptions, Fitter, blend, drive, drive_motion, fit};
pub use handle_motion::{
    HandleFrame, HandleMotion, HandleRig, RestTurn, SkeletonJoint, Twin, turned_rest, turned_skin,
};
pub use metrics::{
    Contacts, Regions, Seams, TORN_RATIO, TORN_REGIONS, arap_loss, mean_vertex_distance,
    point_speeds, torn_edges, torn_vertices, vertex_speeds,
};
pub use rotation::{
    Rot6, best_fit_rigid, mat3_from_rot6, quat_from_rot6, rot6_from_mat3, rot6_from_quat,
};
