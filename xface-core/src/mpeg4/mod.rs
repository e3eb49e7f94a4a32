//! The MPEG-4 face model of ISO/IEC 14496-2: FAPs, feature points and FAPU, as data tables a
//! reader can check against the standard.
//!
//! **Invariant:** FAP numbers are 1-based here and everywhere inside the host.

pub mod angles;
mod faps;
mod fapu;
mod feature_points;

pub use faps::{
    Directionality, EXPRESSIONS, FAP_TABLE, FapInfo, FapMotion, FapRange, PositiveMotion, VISEMES,
    XFACE_LIP_COPIES, fap_by_name, fap_info, fap_twin, xface_lip_copies,
};
pub use fapu::{ANGLE_UNIT, FapUnit, Fapu, FapuEstimate, MissingFeaturePoints};
pub use feature_points::{
    FEATURE_POINTS, FeaturePointId, FeaturePointInfo, UnknownFeaturePoint, feature_point_info,
    group_size,
};
