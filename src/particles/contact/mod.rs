//! Pure pairwise contact kernels. Each takes the geometry of one contact and the pair's
//! precomputed properties and returns the force on the first body (`None`: no
//! interaction); the caller sums them and applies Newton's third law.
//!
//! - [`hertz_mindlin`]: elastic–dissipative contact with tangential history;
//! - [`van_der_waals`]: non-contact attraction (paper Eqs. A.1–A.3);
//! - [`lubrication`]: squeeze-film force below the resolved gap (coupled runs).

pub mod hertz_mindlin;
pub mod lubrication;
pub mod van_der_waals;

use super::Vec3;

/// Geometry and kinematics of one contact, seen from body `i`.
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry {
    /// Unit normal from body `j` (or the wall) to body `i`.
    pub normal: Vec3,
    /// Overlap $\delta = R_i + R_j - |\mathbf x_i - \mathbf x_j|$ (wall: $R_i - d$) [m].
    pub overlap: f64,
    /// Effective radius $R^* = R_iR_j/(R_i+R_j)$ (wall: $R_i$) [m].
    pub r_eff: f64,
    /// Effective mass $m^* = m_im_j/(m_i+m_j)$ (wall: $m_i$) [kg].
    pub m_eff: f64,
    /// Velocity of `i`'s surface relative to `j`'s at the contact point,
    /// $\mathbf v_i - \mathbf v_j - (a_i\boldsymbol\omega_i + a_j\boldsymbol\omega_j)\times\mathbf n$
    /// with lever arms $a$ from the centres to the contact point [m/s].
    pub v_rel: Vec3,
    /// Relative angular velocity $\boldsymbol\omega_i - \boldsymbol\omega_j$ [1/s].
    pub omega_rel: Vec3,
}

/// Force of one contact on body `i`.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactForce {
    /// Normal force (along the normal, repulsive positive) [N].
    pub normal: f64,
    /// Tangential force vector [N] (acts at the contact point: torque $-a_i\mathbf n\times\mathbf F_t$).
    pub tangential: Vec3,
    /// Rolling-resistance torque on `i` [N m] (`-` of it on `j`).
    pub rolling_torque: Vec3,
    /// Elastic energy stored in the contact [J] (energy balance checks).
    pub elastic_energy: f64,
}
