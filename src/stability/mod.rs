//! Slope stability: Bishop's simplified limit equilibrium (independent of the SPH code, so that
//! it can check it) and SPH shear-strength reduction.

pub mod bishop;
pub mod failure;
pub mod pore_field;
pub mod section;
pub mod srm;

use crate::scene::CaseError;

/// Why a slope has no factor of safety.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    #[error("the case has no soil")]
    NoSoil,
    #[error("sections of several soil materials are not supported yet")]
    SeveralMaterials,
    #[error("the soil is linear elastic: it has no strength to reduce")]
    NoStrength,
    /// Water that is neither one phreatic surface nor one level of still water over the
    /// whole section.
    #[error(
        "the case's free water is not one phreatic surface nor one rectangle of still water \
         spanning the soil from its base: Bishop's method here needs a single water level"
    )]
    FreeWater,
    #[error("the SPH strength reduction does not run cases with water yet")]
    WaterInTrials,
    #[error("--pore-pressure-from is for Bishop's method (--method bishop) only")]
    FieldWithoutBishop,
    /// A c = 0 face steeper than φ: the critical circle degenerates to a point on the face.
    #[error(
        "cohesionless soil (c = 0) with a face steeper than its friction angle \
         ({steepest:.1}° > {friction_angle}°): the critical circle shrinks to a point on \
         the face and F → tan φ / tan β; a circular-slip factor of safety means nothing here"
    )]
    CohesionlessFace { steepest: f64, friction_angle: f64 },
    #[error("no admissible slip circle was found")]
    NoSlipCircle,
    /// A strength-reduced trial case was refused (e.g. its K0 leaves the reduced yield surface).
    #[error(transparent)]
    Trial(#[from] CaseError),
    #[error("the trial did not settle")]
    NotSettled,
    #[error("the slope fails even with 20× its strength")]
    FailsAtAnyStrength,
    #[error("the slope stands even at 1/20 of its strength")]
    StandsAtAnyStrength,
}
