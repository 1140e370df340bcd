//! Implicit lubrication: backward Euler on the film forces, so the scheme
//! stays stable when the film relaxation time m*/c_n ~ 10⁻⁶…10⁻¹² s is far
//! below dt (physics.md §2). Both schemes start from the velocities the step's
//! other forces predict, x_p = x + dt M⁻¹ F_other, and return the film forces
//! F_lub at the end-of-step velocities; the integrator then applies them like
//! any other force, so what is recorded is what moved the particles.
//!
//! * conjugate gradient (the default): (M/dt + Bᵀ K B) x' = M x_p/dt for all
//!   particles at once (translations and rotations), preconditioned by each
//!   particle's own 3×3 blocks (M/dt + its films' c_n n nᵀ + c_t (1 − n nᵀ),
//!   and likewise for ω), started from the start-of-step velocity of every
//!   particle that has films (the creep it is already in; x_p for the
//!   others, whose rows that solves exactly). Both the start and the
//!   preconditioner are functions of the saved state, so a resumed run takes
//!   the same iterations. Dot products are summed in fixed blocks of
//!   particles in block order (deterministic for any thread count). Cost:
//!   one film pass per iteration.
//! * pairwise: each film a dashpot on its own, c → c/(1 + c dt z/m*), with m*
//!   the pair's (drag-augmented) reduced mass and z the larger film count of
//!   its two particles. Exact backward Euler for a particle with one film;
//!   with z ≥ 2 stiff films (c dt/m* ≫ 1) a film's force saturates near
//!   m*/(z dt), so creep is set by dt and inertia instead of η: the scheme is
//!   refused where that error can exceed 2 % (`stability.rs`). Cost: one pass
//!   over the films, like the explicit scheme.

use rayon::prelude::*;

use super::films::FilmWork;
use super::{LubricationModel, LubricationStats};
use crate::neighbors::NeighborList;
use crate::params::Params;
use crate::state::{ParticleState, Vec3};

type Mat3 = nalgebra::Matrix3<f64>;

/// Particles per block of a dot product: fixed, independent of the threads.
const DOT_BLOCK: usize = 256;

/// Predicted end-of-step velocities under the other forces alone.
pub(crate) struct Prediction<'a> {
    pub velocity: &'a [Vec3],
    pub angular_velocity: &'a [Vec3],
    /// Drag-augmented inertia of each particle (m + c_resp dt).
    pub effective_mass: &'a [f64],
}

/// In a 2D slab the particles move in x–y and turn about z only.
#[inline]
fn planar(params: &Params, v: &mut Vec3, w: &mut Vec3) {
    if params.dimension == 2 {
        v.z = 0.0;
        w.x = 0.0;
        w.y = 0.0;
    }
}

/// Predict x_p = x + dt M⁻¹ F_other (v and ω).
pub(crate) fn predict(
    params: &Params,
    p: &ParticleState,
    force: &(dyn Fn(usize) -> Vec3 + Sync),
    torque: &[Vec3],
    v_out: &mut Vec<Vec3>,
    w_out: &mut Vec<Vec3>,
) {
    let n = p.len();
    v_out.resize(n, Vec3::zeros());
    w_out.resize(n, Vec3::zeros());
    let dt = params.dt;
    v_out
        .par_iter_mut()
        .zip(w_out.par_iter_mut())
        .enumerate()
        .for_each(|(k, (v, w))| {
            let mut dv = force(k) * (params.inv_mass[k] * dt);
            let mut dw = torque[k] * (params.inv_inertia[k] * dt);
            planar(params, &mut dv, &mut dw);
            *v = p.velocity[k] + dv;
            *w = p.angular_velocity[k] + dw;
        });
}

/// Pairwise implicit dashpots: film forces at the predicted velocities with
/// every coefficient c replaced by c/(1 + c dt z/m*).
#[allow(clippy::too_many_arguments)]
pub(crate) fn pairwise(
    params: &Params,
    p: &ParticleState,
    neighbors: &NeighborList,
    work: &mut FilmWork,
    prediction: &Prediction,
    force_out: &mut [Vec3],
    torque_out: &mut [Vec3],
) {
    let dt = params.dt;
    let m_eff = prediction.effective_mass;
    let count = &work.count;
    let soften = |c: f64, z: f64, inverse_mass: f64| c / (1.0 + c * dt * z * inverse_mass);
    work.pairs
        .par_iter_mut()
        .zip(neighbors.pairs.par_iter())
        .for_each(|(film, pair)| {
            if !film.active {
                return;
            }
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            let z = count[i].max(count[j]) as f64;
            let inv_mn = 1.0 / m_eff[i] + 1.0 / m_eff[j];
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let inv_mt = inv_mn + ri * ri * params.inv_inertia[i] + rj * rj * params.inv_inertia[j];
            film.resistance.normal = soften(film.resistance.normal, z, inv_mn);
            film.resistance.tangential = soften(film.resistance.tangential, z, inv_mt);
        });
    work.walls.par_iter_mut().enumerate().for_each(|(k, walls)| {
        let z = count[k] as f64;
        let r = p.radius[k];
        let inv_mn = 1.0 / m_eff[k];
        let inv_mt = inv_mn + r * r * params.inv_inertia[k];
        for film in walls.iter_mut().filter(|f| f.active) {
            film.resistance.normal = soften(film.resistance.normal, z, inv_mn);
            film.resistance.tangential = soften(film.resistance.tangential, z, inv_mt);
        }
    });
    work.compact(p, neighbors);
    work.forces(
        p,
        prediction.velocity,
        prediction.angular_velocity,
        force_out,
        torque_out,
    );
}

/// Scratch vectors of the conjugate-gradient solve, kept between steps.
#[derive(Debug, Clone, Default)]
pub(crate) struct CgWork {
    x_v: Vec<Vec3>,
    x_w: Vec<Vec3>,
    r_v: Vec<Vec3>,
    r_w: Vec<Vec3>,
    z_v: Vec<Vec3>,
    z_w: Vec<Vec3>,
    p_v: Vec<Vec3>,
    p_w: Vec<Vec3>,
    a_v: Vec<Vec3>,
    a_w: Vec<Vec3>,
    /// The film forces and torques at x (kept along with x) and at p.
    f_v: Vec<Vec3>,
    f_w: Vec<Vec3>,
    fp_v: Vec<Vec3>,
    fp_w: Vec<Vec3>,
    /// Inverses of each particle's 3×3 diagonal blocks (translation, rotation).
    block_v: Vec<Mat3>,
    block_w: Vec<Mat3>,
    /// Per block of particles: a dot product's partial sum.
    blocks: Vec<f64>,
    /// Per particle: its films' stiffness per step, S_k = dt Σ c / m (the
    /// larger of translation, Σ max(c_n, c_t) over m_eff, and rotation,
    /// Σ R² c_t over I).
    stiffness: Vec<f64>,
}

/// Σ_k a_v·b_v + a_w·b_w, in fixed blocks of particles folded in block order.
fn dot(a_v: &[Vec3], a_w: &[Vec3], b_v: &[Vec3], b_w: &[Vec3]) -> f64 {
    let blocks: Vec<f64> = a_v
        .par_chunks(DOT_BLOCK)
        .zip(a_w.par_chunks(DOT_BLOCK))
        .zip(b_v.par_chunks(DOT_BLOCK).zip(b_w.par_chunks(DOT_BLOCK)))
        .map(|((av, aw), (bv, bw))| {
            let mut s = 0.0;
            for k in 0..av.len() {
                s += av[k].dot(&bv[k]) + aw[k].dot(&bw[k]);
            }
            s
        })
        .collect();
    blocks.iter().fold(0.0, |s, b| s + b)
}

/// y ← y + α x (both parts).
fn axpy(alpha: f64, x_v: &[Vec3], x_w: &[Vec3], y_v: &mut [Vec3], y_w: &mut [Vec3]) {
    y_v.par_iter_mut()
        .zip(x_v.par_iter())
        .for_each(|(y, x)| *y += alpha * x);
    y_w.par_iter_mut()
        .zip(x_w.par_iter())
        .for_each(|(y, x)| *y += alpha * x);
}

/// A x = M/dt x − F with F the film forces of x, with fixed-rotation ω rows
/// the identity and the slab's out-of-plane components zero.
#[allow(clippy::too_many_arguments)]
fn combine(
    params: &Params,
    m_eff: &[f64],
    x_v: &[Vec3],
    x_w: &[Vec3],
    f_v: &[Vec3],
    f_w: &[Vec3],
    out_v: &mut [Vec3],
    out_w: &mut [Vec3],
) {
    let dt = params.dt;
    out_v
        .par_iter_mut()
        .zip(out_w.par_iter_mut())
        .enumerate()
        .for_each(|(k, (av, aw))| {
            let mut v = m_eff[k] / dt * x_v[k] - f_v[k];
            let inv_i = params.inv_inertia[k];
            let mut w = if inv_i > 0.0 {
                x_w[k] / (inv_i * dt) - f_w[k]
            } else {
                x_w[k]
            };
            planar(params, &mut v, &mut w);
            *av = v;
            *aw = w;
        });
}

/// a = A p as [`combine`] finds it, with the film forces of p kept and p·a
/// summed like [`dot`] in the same pass (one task per block of the dot
/// product).
fn apply_dot(params: &Params, p: &ParticleState, work: &mut FilmWork, m_eff: &[f64], cg: &mut CgWork) -> f64 {
    work.pair_forces(&cg.p_v, &cg.p_w);
    let work = &*work;
    let dt = params.dt;
    let CgWork {
        p_v,
        p_w,
        a_v,
        a_w,
        fp_v,
        fp_w,
        blocks,
        ..
    } = cg;
    let (p_v, p_w) = (&*p_v, &*p_w);
    blocks.resize(p_v.len().div_ceil(DOT_BLOCK), 0.0);
    a_v.par_chunks_mut(DOT_BLOCK)
        .zip(a_w.par_chunks_mut(DOT_BLOCK))
        .zip(fp_v.par_chunks_mut(DOT_BLOCK).zip(fp_w.par_chunks_mut(DOT_BLOCK)))
        .zip(blocks.par_iter_mut())
        .enumerate()
        .for_each(|(c, (((a_v, a_w), (fp_v, fp_w)), sum))| {
            let first = c * DOT_BLOCK;
            let mut s = 0.0;
            for (m, (fv, tw)) in a_v.iter_mut().zip(a_w.iter_mut()).enumerate() {
                let k = first + m;
                let (film_f, film_t) = work.gather(p, k, p_v, p_w);
                fp_v[m] = film_f;
                fp_w[m] = film_t;
                let mut av = m_eff[k] / dt * p_v[k] - film_f;
                let inv_i = params.inv_inertia[k];
                let mut aw = if inv_i > 0.0 {
                    p_w[k] / (inv_i * dt) - film_t
                } else {
                    p_w[k]
                };
                planar(params, &mut av, &mut aw);
                *fv = av;
                *tw = aw;
                s += p_v[k].dot(&av) + p_w[k].dot(&aw);
            }
            *sum = s;
        });
    blocks.iter().fold(0.0, |s, b| s + b)
}

/// x += α p and the film forces at x with it, r −= α a, z = D⁻¹ r,
/// returning r·z summed like [`dot`].
fn update(params: &Params, alpha: f64, cg: &mut CgWork) -> f64 {
    let CgWork {
        x_v,
        x_w,
        r_v,
        r_w,
        z_v,
        z_w,
        p_v,
        p_w,
        a_v,
        a_w,
        f_v,
        f_w,
        fp_v,
        fp_w,
        block_v,
        block_w,
        blocks,
        ..
    } = cg;
    let neg = -alpha;
    f_v.par_chunks_mut(DOT_BLOCK)
        .zip(f_w.par_chunks_mut(DOT_BLOCK))
        .zip(fp_v.par_chunks(DOT_BLOCK).zip(fp_w.par_chunks(DOT_BLOCK)))
        .for_each(|((f_v, f_w), (fp_v, fp_w))| {
            for m in 0..f_v.len() {
                f_v[m] += alpha * fp_v[m];
                f_w[m] += alpha * fp_w[m];
            }
        });
    x_v.par_chunks_mut(DOT_BLOCK)
        .zip(x_w.par_chunks_mut(DOT_BLOCK))
        .zip(r_v.par_chunks_mut(DOT_BLOCK).zip(r_w.par_chunks_mut(DOT_BLOCK)))
        .zip(z_v.par_chunks_mut(DOT_BLOCK).zip(z_w.par_chunks_mut(DOT_BLOCK)))
        .zip(blocks.par_iter_mut())
        .enumerate()
        .for_each(|(c, ((((x_v, x_w), (r_v, r_w)), (z_v, z_w)), sum))| {
            let first = c * DOT_BLOCK;
            let mut s = 0.0;
            for m in 0..x_v.len() {
                let k = first + m;
                x_v[m] += alpha * p_v[k];
                x_w[m] += alpha * p_w[k];
                r_v[m] += neg * a_v[k];
                r_w[m] += neg * a_w[k];
                let mut v = block_v[k] * r_v[m];
                let mut w = block_w[k] * r_w[m];
                planar(params, &mut v, &mut w);
                z_v[m] = v;
                z_w[m] = w;
                s += r_v[m].dot(&v) + r_w[m].dot(&w);
            }
            *sum = s;
        });
    blocks.iter().fold(0.0, |s, b| s + b)
}

/// The inverse of a symmetric positive-definite 3×3 block (identity if singular).
fn invert_block(a: &Mat3) -> Mat3 {
    a.try_inverse().unwrap_or_else(Mat3::identity)
}

/// z = D⁻¹ r with D the per-particle blocks, out-of-slab components zero.
fn precondition(
    params: &Params,
    block_v: &[Mat3],
    block_w: &[Mat3],
    r_v: &[Vec3],
    r_w: &[Vec3],
    z_v: &mut [Vec3],
    z_w: &mut [Vec3],
) {
    z_v.par_iter_mut()
        .zip(z_w.par_iter_mut())
        .enumerate()
        .for_each(|(k, (zv, zw))| {
            let mut v = block_v[k] * r_v[k];
            let mut w = block_w[k] * r_w[k];
            planar(params, &mut v, &mut w);
            *zv = v;
            *zw = w;
        });
}

/// The global backward-Euler solve: returns the film forces and torques at
/// the end-of-step velocities x' of (M/dt + Bᵀ K B) x' = M x_p/dt.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conjugate_gradient(
    params: &Params,
    lub: &LubricationModel,
    p: &ParticleState,
    work: &mut FilmWork,
    cg: &mut CgWork,
    prediction: &Prediction,
    force_out: &mut [Vec3],
    torque_out: &mut [Vec3],
    stats: &mut LubricationStats,
) {
    let n = p.len();
    let dt = params.dt;
    let m_eff = prediction.effective_mass;
    for v in [
        &mut cg.x_v,
        &mut cg.x_w,
        &mut cg.r_v,
        &mut cg.r_w,
        &mut cg.z_v,
        &mut cg.z_w,
        &mut cg.p_v,
        &mut cg.p_w,
        &mut cg.a_v,
        &mut cg.a_w,
        &mut cg.f_v,
        &mut cg.f_w,
        &mut cg.fp_v,
        &mut cg.fp_w,
    ] {
        v.resize(n, Vec3::zeros());
    }
    cg.block_v.resize(n, Mat3::identity());
    cg.block_w.resize(n, Mat3::identity());
    let fixed = |k: usize| params.inv_inertia[k] == 0.0;

    // Right-hand side b = M x_p/dt; a fixed-rotation particle's ω stays at ω_p,
    // so its films' response to ω_p moves to the right-hand side.
    let any_fixed = (0..n).any(fixed);
    {
        let (b_v, b_w) = (&mut cg.r_v, &mut cg.r_w);
        if any_fixed {
            cg.p_v.iter_mut().for_each(|v| *v = Vec3::zeros());
            for k in 0..n {
                cg.p_w[k] = if fixed(k) {
                    prediction.angular_velocity[k]
                } else {
                    Vec3::zeros()
                };
            }
            work.forces(p, &cg.p_v, &cg.p_w, &mut cg.a_v, &mut cg.a_w);
        } else {
            cg.a_v.iter_mut().for_each(|v| *v = Vec3::zeros());
            cg.a_w.iter_mut().for_each(|v| *v = Vec3::zeros());
        }
        b_v.par_iter_mut()
            .zip(b_w.par_iter_mut())
            .enumerate()
            .for_each(|(k, (bv, bw))| {
                let mut v = m_eff[k] / dt * prediction.velocity[k] + cg.a_v[k];
                let mut w = if fixed(k) {
                    Vec3::zeros()
                } else {
                    prediction.angular_velocity[k] / (params.inv_inertia[k] * dt) + cg.a_w[k]
                };
                planar(params, &mut v, &mut w);
                *bv = v;
                *bw = w;
            });
        cg.f_v.copy_from_slice(&cg.a_v);
        cg.f_w.copy_from_slice(&cg.a_w);
    }
    // Block-Jacobi preconditioner: each particle's own 3×3 blocks of A,
    // M/dt + Σ (c_n n nᵀ + c_t (1 − n nᵀ)) for v and I/dt + Σ R² c_t (1 − n nᵀ)
    // for ω (symmetric positive definite: M/dt > 0), inverted once per step.
    cg.stiffness.resize(n, 0.0);
    {
        let work = &*work;
        cg.block_v
            .par_iter_mut()
            .zip(cg.block_w.par_iter_mut())
            .zip(cg.stiffness.par_iter_mut())
            .enumerate()
            .for_each(|(k, ((bv, bw), stiffness))| {
                let (mut c_v, mut c_w) = (0.0, 0.0);
                let r = p.radius[k];
                let mut a_v = Mat3::identity() * (m_eff[k] / dt);
                let mut a_w = if fixed(k) {
                    Mat3::identity()
                } else {
                    Mat3::identity() / (params.inv_inertia[k] * dt)
                };
                for (normal, resistance) in work.films_of(k) {
                    let nn = normal * normal.transpose();
                    let across = Mat3::identity() - nn;
                    let (c_n, c_t) = (resistance.normal, resistance.tangential);
                    a_v += nn * c_n + across * c_t;
                    c_v += c_n.max(c_t);
                    if !fixed(k) {
                        a_w += across * (r * r * c_t);
                        c_w += r * r * c_t;
                    }
                }
                *stiffness = (c_v * dt / m_eff[k]).max(c_w * dt * params.inv_inertia[k]);
                *bv = invert_block(&a_v);
                *bw = invert_block(&a_w);
            });
    }
    let b_norm = {
        let (bv, bw) = (&cg.r_v, &cg.r_w);
        precondition(params, &cg.block_v, &cg.block_w, bv, bw, &mut cg.z_v, &mut cg.z_w);
        dot(bv, bw, &cg.z_v, &cg.z_w).sqrt()
    };
    // x0: the start-of-step velocities of the particles with films (a creeping
    // bed is already near its solution, where x_p is off by dt·g), x_p for the
    // others (exact for their uncoupled rows); r = b − A x0.
    for k in 0..n {
        let filmed = work.count[k] > 0;
        let mut v = if filmed { p.velocity[k] } else { prediction.velocity[k] };
        let mut w = if fixed(k) {
            Vec3::zeros()
        } else if filmed {
            p.angular_velocity[k]
        } else {
            prediction.angular_velocity[k]
        };
        planar(params, &mut v, &mut w);
        cg.x_v[k] = v;
        cg.x_w[k] = w;
    }
    work.forces(p, &cg.x_v, &cg.x_w, &mut cg.fp_v, &mut cg.fp_w);
    combine(
        params,
        m_eff,
        &cg.x_v,
        &cg.x_w,
        &cg.fp_v,
        &cg.fp_w,
        &mut cg.a_v,
        &mut cg.a_w,
    );
    axpy(1.0, &cg.fp_v, &cg.fp_w, &mut cg.f_v, &mut cg.f_w);
    axpy(-1.0, &cg.a_v, &cg.a_w, &mut cg.r_v, &mut cg.r_w);
    precondition(
        params,
        &cg.block_v,
        &cg.block_w,
        &cg.r_v,
        &cg.r_w,
        &mut cg.z_v,
        &mut cg.z_w,
    );
    cg.p_v.copy_from_slice(&cg.z_v);
    cg.p_w.copy_from_slice(&cg.z_w);
    let mut rz = dot(&cg.r_v, &cg.r_w, &cg.z_v, &cg.z_w);
    // Stop at a residual of `tolerance` / (1 + S), S the stiffest particle's
    // films per step: D⁻¹A's condition number grows as 1 + S (the films'
    // stiff modes against the inertia-only ones: rolling without slip, a
    // bed's collective sliding), so this bounds the velocity error at about
    // `tolerance` of ‖x'‖ where a loose residual would not (below ε‖b‖ only
    // rounding is left).
    let stiffest = cg.stiffness.iter().fold(0.0, |s: f64, &k| s.max(k));
    let relative = lub.tolerance / (1.0 + stiffest);
    let target = (relative * b_norm).max(f64::EPSILON * b_norm);
    let mut iterations = 0;
    while rz.max(0.0).sqrt() > target && iterations < lub.max_iterations {
        let p_ap = apply_dot(params, p, work, m_eff, cg);
        if p_ap <= 0.0 {
            break;
        }
        let alpha = rz / p_ap;
        let rz_new = update(params, alpha, cg);
        let beta = rz_new / rz;
        rz = rz_new;
        let (zv, zw) = (&cg.z_v, &cg.z_w);
        cg.p_v
            .par_chunks_mut(DOT_BLOCK)
            .zip(zv.par_chunks(DOT_BLOCK))
            .for_each(|(p, z)| p.iter_mut().zip(z).for_each(|(p, z)| *p = z + beta * *p));
        cg.p_w
            .par_chunks_mut(DOT_BLOCK)
            .zip(zw.par_chunks(DOT_BLOCK))
            .for_each(|(p, z)| p.iter_mut().zip(z).for_each(|(p, z)| *p = z + beta * *p));
        iterations += 1;
    }
    let residual = if b_norm > 0.0 { rz.max(0.0).sqrt() / b_norm } else { 0.0 };
    stats.iterations = iterations;
    stats.residual = residual;
    if residual > relative.max(f64::EPSILON) {
        stats.unconverged_steps += 1;
    }
    // The film forces at x' (fixed-rotation particles at ω_p), kept along
    // with x: F(x0) + Σ α F(p), the same linear map.
    force_out.copy_from_slice(&cg.f_v);
    torque_out.copy_from_slice(&cg.f_w);
}
