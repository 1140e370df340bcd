//! Soft-sphere contact: linear spring–dashpot with a Coulomb-capped
//! tangential spring (Cundall & Strack 1979, as in MFIX-DEM; Garg et al.
//! 2012, "Documentation of open-source MFIX-DEM software", §2).

use crate::params::ContactLaw;
use crate::state::Vec3;

/// The geometry and relative motion of a contact, seen from particle i.
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry {
    /// Overlap δ = R_i + R_j − |x_j − x_i| (> 0 in contact), m.
    pub overlap: f64,
    /// Unit normal from i towards j (or towards the wall).
    pub normal: Vec3,
    /// Velocity of i's surface relative to j's at the contact point, m/s.
    pub relative_velocity: Vec3,
    /// m* = m_i m_j/(m_i + m_j); m_i for a wall.
    pub reduced_mass: f64,
}

/// The contact force on particle i: normal and tangential parts (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    pub normal: Vec3,
    pub tangential: Vec3,
}

/// Linear spring–dashpot with Coulomb friction.
///
/// F_n = −(k_n δ + η_n v_n) n with v_n = v_rel·n (positive closing);
/// ξ_t is carried into the current tangent plane, grows by v_t dt, and
/// F_t = −k_t ξ_t − η_t v_t is capped at μ|F_n|; on slip, ξ_t is rescaled so
/// that spring and dashpot together give exactly the cap (LAMMPS
/// `gran/hooke/history` convention). `spring` is updated in place.
pub fn spring_dashpot(law: &ContactLaw, g: &ContactGeometry, spring: &mut Vec3, dt: f64) -> ContactForce {
    spring_dashpot_damped(law, g, law.normal_damping(g.reduced_mass), spring, dt)
}

/// [`spring_dashpot`] with η_n = `law.normal_damping(g.reduced_mass)` given,
/// for loops that reuse it over pairs of the same masses.
#[inline]
pub fn spring_dashpot_damped(
    law: &ContactLaw,
    g: &ContactGeometry,
    eta_n: f64,
    spring: &mut Vec3,
    dt: f64,
) -> ContactForce {
    let n = g.normal;
    let v_n = g.relative_velocity.dot(&n);
    let normal = -(law.kn * g.overlap + eta_n * v_n) * n;

    let v_t = g.relative_velocity - v_n * n;
    // Keep the spring in the tangent plane as the contact rolls, at its length.
    let length = spring.norm();
    let mut xi = *spring - spring.dot(&n) * n;
    let projected = xi.norm();
    if projected > 0.0 {
        xi *= length / projected;
    }
    xi += v_t * dt;
    let eta_t = law.etat_over_etan * eta_n;
    let mut tangential = -law.kt * xi - eta_t * v_t;
    let cap = law.friction * normal.norm();
    let magnitude = tangential.norm();
    if magnitude > cap {
        tangential *= cap / magnitude;
        xi = if law.kt > 0.0 {
            -(tangential + eta_t * v_t) / law.kt
        } else {
            Vec3::zeros()
        };
    }
    // `+ 0.0` turns −0.0 into +0.0, so a zero spring has one bit pattern.
    *spring = xi.add_scalar(0.0);
    ContactForce { normal, tangential }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(en: f64, friction: f64) -> ContactLaw {
        ContactLaw::new(1000.0, en, friction, 2.0 / 7.0, 0.5)
    }

    #[test]
    fn elastic_normal_force_is_the_spring() {
        // δ = 1e-5 m, kn = 1000 N/m, e = 1 (no dashpot): |F| = 0.01 N along −n.
        let g = ContactGeometry {
            overlap: 1e-5,
            normal: Vec3::new(1.0, 0.0, 0.0),
            relative_velocity: Vec3::new(0.2, 0.0, 0.0),
            reduced_mass: 1e-4,
        };
        let mut s = Vec3::zeros();
        let f = spring_dashpot(&law(1.0, 0.5), &g, &mut s, 1e-6);
        assert!((f.normal - Vec3::new(-0.01, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(f.tangential, Vec3::zeros());
    }

    #[test]
    fn dashpot_adds_eta_times_approach_speed() {
        // e = 0.5, m* = 1e-4: η_n = 2√(0.1)·0.215454 = 0.136265; v_n = 0.2
        // → F_n = −(0.01 + 0.027253) = −0.037253 N.
        let g = ContactGeometry {
            overlap: 1e-5,
            normal: Vec3::new(0.0, 1.0, 0.0),
            relative_velocity: Vec3::new(0.0, 0.2, 0.0),
            reduced_mass: 1e-4,
        };
        let mut s = Vec3::zeros();
        let f = spring_dashpot(&law(0.5, 0.5), &g, &mut s, 1e-6);
        assert!((f.normal.y + 0.037253).abs() < 1e-6, "{}", f.normal.y);
    }

    #[test]
    fn sliding_is_capped_by_coulomb() {
        // F_n = 0.01 N, μ = 0.3: a fast slide gives |F_t| = 0.003 N opposing v_t,
        // and the spring is rescaled so −k_t ξ − η_t v_t is that cap.
        let l = law(1.0, 0.3);
        let g = ContactGeometry {
            overlap: 1e-5,
            normal: Vec3::new(0.0, 0.0, 1.0),
            relative_velocity: Vec3::new(1.0, 0.0, 0.0),
            reduced_mass: 1e-4,
        };
        let mut s = Vec3::new(1e-3, 0.0, 0.0);
        let f = spring_dashpot(&l, &g, &mut s, 1e-6);
        assert!((f.tangential - Vec3::new(-0.003, 0.0, 0.0)).norm() < 1e-15);
        assert!((-l.kt * s - f.tangential).norm() < 1e-15);
    }

    #[test]
    fn stuck_contact_is_a_spring() {
        // Below the cap: F_t = −k_t (ξ + v_t dt), k_t = 2/7·1000.
        let l = law(1.0, 10.0);
        let g = ContactGeometry {
            overlap: 1e-5,
            normal: Vec3::new(0.0, 0.0, 1.0),
            relative_velocity: Vec3::new(0.01, 0.0, 0.0),
            reduced_mass: 1e-4,
        };
        let mut s = Vec3::new(1e-6, 0.0, 0.0);
        let f = spring_dashpot(&l, &g, &mut s, 1e-5);
        let expected = -(2000.0 / 7.0) * (1e-6 + 1e-7);
        assert!((f.tangential.x - expected).abs() < 1e-15, "{}", f.tangential.x);
    }
}
