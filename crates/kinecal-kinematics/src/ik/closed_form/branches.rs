//! The branches of the closed forms (see the parent module for the derivations): from the roots of joint 1
//! (shoulder), joints 2–3 (elbow) and 4–6 (wrist) (`roots.rs`), up to eight raw solutions as (cos, sin) pairs with
//! their configuration flags, and their angles.

use super::roots::{
    arm_roots, cross2, dot2, mul_rz, planar_angle, rz, rz_t, shoulder_roots, wrist_roots, Cs, Roots,
};
use super::ClosedForm;
use crate::ik::structure::Structure;
use crate::ik::{Configuration, Elbow, Shoulder, Target, Wrist};
use nalgebra::{Matrix3, Point3, Vector3};
use wide::f64x4;

/// Below this squared sine of the angle between axes 4 and 6 (≈ 1.8° apart), the spherical wrist's joints 4 and 6
/// are solved one from the other (their sum is what the orientation fixes there); above it, independently.
const WRIST_APART: f64 = 1e-3;

/// One closed-form solution in joint rotations θ, before the reading map: per joint, the index of its (cos, sin)
/// pair in [`RawSet`]'s lanes (a pair shared by several solutions — joint 1 by up to four, joints 2 and 3 by two —
/// is stored once).
#[derive(Clone, Copy, Debug)]
pub(super) struct Raw {
    pub(super) lane: [u8; 6],
    pub(super) config: Configuration,
    pub(super) singular: bool,
}

/// Lanes of [`RawSet`]: at most 2 + 2·4 + 3·8 = 34 distinct angles for either structure (joint 1: 2 roots; per
/// shoulder root and elbow or wrist root, 2 angles; per solution, 3), rounded up to whole `f64x4` vectors.
pub(super) const LANES: usize = 36;

/// Up to 8 raw solutions, the (cos, sin) pairs of their angles (the last one of each branch only up to a positive
/// factor, as only its atan2 is taken) and, if there is no solution, why.
pub(super) struct RawSet {
    pub(super) n: usize,
    pub(super) sol: [Raw; 8],
    /// Cosines and sines of the distinct angles, `nl` of them.
    lc: [f64; LANES],
    ls: [f64; LANES],
    nl: usize,
    pub(super) short: f64,
    pub(super) why: &'static str,
}

impl RawSet {
    /// Store the angle `a`, returning its lane.
    #[inline]
    fn lane(&mut self, a: Cs) -> u8 {
        // Never more than `LANES` (see there); a saturated lane would only alias the last angle.
        let k = self.nl.min(LANES - 1);
        debug_assert!(self.nl < LANES);
        self.lc[k] = a.c;
        self.ls[k] = a.s;
        self.nl = k + 1;
        k as u8
    }
    fn push(&mut self, r: Raw) {
        if self.n < 8 {
            self.sol[self.n] = r;
            self.n += 1;
        }
    }
    fn miss(&mut self, short: f64, why: &'static str) {
        if self.n == 0 && (self.why.is_empty() || short < self.short) {
            self.short = short;
            self.why = why;
        }
    }
}

impl ClosedForm {
    /// The raw solutions (rotations θ, flags) of `target`.
    pub(super) fn raw(
        &self,
        target: &Target,
        reference: &[f64; 6],
        sing_tol: f64,
        clamp: bool,
        joint1: Option<Cs>,
    ) -> RawSet {
        let g = &self.g;
        let theta_ref: [f64; 6] =
            std::array::from_fn(|j| g.joints[j].gain * reference[j] + g.joints[j].offset);
        let mut set = RawSet {
            n: 0,
            sol: [Raw {
                lane: [0; 6],
                config: Configuration::from_index(0),
                singular: false,
            }; 8],
            lc: [1.0; LANES],
            ls: [0.0; LANES],
            nl: 0,
            short: 0.0,
            why: "",
        };
        let rt = &target.rotation;
        let x_world = rt * g.x_tcp + target.position;
        let x_f1 = g.c0_inv.transform_point(&Point3::from(x_world)).coords;
        let r1 = match joint1 {
            Some(c) => Roots {
                n: 1,
                cs: [c, c],
                sine: 1.0,
                short: 0.0,
            },
            None => shoulder_roots(g, &x_f1, theta_ref[0], clamp),
        };
        if r1.n == 0 {
            set.miss(
                r1.short,
                "the wrist point is closer to axis 1 than the arm's lateral offset allows",
            );
            return set;
        }
        let r0 = g.c0.rotation.matrix();
        let rt_r6t = rt * g.r6.transpose();
        // Spherical wrist: columns 2 and 0 of R₀ᵀ·Rt·R₆ᵀ, turned into the joint-4 frame of each branch below (only
        // those two columns of the wrist rotation are used).
        let w = if g.structure == Structure::SphericalWrist {
            r0.tr_mul(&rt_r6t)
        } else {
            Matrix3::zeros()
        };
        let (w2, w0) = (w.column(2).into_owned(), w.column(0).into_owned());
        for &c1 in &r1.cs[..r1.n] {
            let l1 = set.lane(c1);
            let x_l1 = rz_t(c1, &x_f1);
            let side = g.m.dot(&x_l1);
            let shoulder = if side * g.front_sign >= 0.0 {
                Shoulder::Front
            } else {
                Shoulder::Back
            };
            let sing1 = r1.sine < sing_tol;
            match g.structure {
                Structure::SphericalWrist => {
                    let u = g.ra.tr_mul(&(x_l1 - g.ta));
                    let (r23, th2, short) = arm_roots(g, &u, clamp);
                    if r23.n == 0 {
                        set.miss(short, "the wrist centre is outside the reach of the arm");
                        continue;
                    }
                    // Columns 2 and 0 of (R₀·Rz(θ₁)·R_a)ᵀ·Rt·R₆ᵀ.
                    let (y2, y0) = (g.ra.tr_mul(&rz_t(c1, &w2)), g.ra.tr_mul(&rz_t(c1, &w0)));
                    for k in 0..r23.n {
                        let phi = r23.cs[k];
                        let elbow = self.elbow(phi, side);
                        let c2 = th2[k];
                        let c3 = Cs {
                            c: phi.c,
                            s: g.s2 * phi.s,
                        };
                        let (l2, l3) = (set.lane(c2), set.lane(c3));
                        // The wrist rotation Mw = R_F4ᵀ·Rt·R₆ᵀ with R_F4 = R₀·Rz(θ₁)·R_a·Rz(θ₂ + φ)·R₂₃ (axes
                        // 2 ∥ 3: R(C₂)·Rz(θ₃) = Rz(φ)·R(C₂)); its columns 2 (m) and 0 (m0).
                        let c23 = c2.add(phi);
                        let m = g.r23.tr_mul(&rz_t(c23, &y2));
                        let m0 = g.r23.tr_mul(&rz_t(c23, &y0));
                        // Axis 4 seen from the TCP side, Mwᵀ·e_z = Wᵀ·R_F4·e_z (W = R₀ᵀ·Rt·R₆ᵀ): joint 6 turns it
                        // onto axis 4 seen from the joint-6 frame.
                        let k6 =
                            w.tr_mul(&rz(c1, &(g.ra * rz(c23, &g.r23.column(2).into_owned()))));
                        let r5 = wrist_roots(g, m.z, clamp);
                        if r5.n == 0 {
                            set.miss(r5.short, "the orientation is outside the wrist's range");
                            continue;
                        }
                        for &c5 in &r5.cs[..r5.n] {
                            let v5 = g.r4 * rz(c5, &g.a6);
                            // |v5| = 1: the sine of the angle between axes 4 and 6.
                            let wsin2 = v5.xy().norm_squared();
                            let (c4, c6) = if wsin2 >= WRIST_APART {
                                // Joint 4 turns axis 6 (v5, joint-4 frame) onto m, joint 6 turns k6 onto axis 4
                                // seen from the joint-6 frame: two independent planar angles, of which only the
                                // atan2 is taken (no normalisation).
                                let gv = g.r5.tr_mul(&rz_t(c5, &g.b));
                                (
                                    Cs {
                                        c: dot2(&v5, &m),
                                        s: cross2(&v5, &m),
                                    },
                                    Cs {
                                        c: dot2(&k6, &gv),
                                        s: cross2(&k6, &gv),
                                    },
                                )
                            } else {
                                // Near the wrist singularity only θ₄ + θ₆ is well defined: θ₄ from v5 (the
                                // reference when axes 4 and 6 are aligned), θ₆ from it through
                                // Rz(θ₆) = (Rz(θ₄)·R₄·Rz(θ₅)·R₅)ᵀ·Mw, the first column from Mw's (only x and y).
                                let c4 =
                                    planar_angle(&v5, &m).unwrap_or_else(|| Cs::of(theta_ref[3]));
                                let p = rz_t(c5, &g.r4.tr_mul(&rz_t(c4, &m0)));
                                (
                                    c4,
                                    Cs {
                                        c: g.r5.column(0).dot(&p),
                                        s: g.r5.column(1).dot(&p),
                                    },
                                )
                            };
                            let lane = [l1, l2, l3, set.lane(c4), set.lane(c5), set.lane(c6)];
                            set.push(Raw {
                                lane,
                                config: Configuration {
                                    shoulder,
                                    elbow,
                                    wrist: self.wrist(&v5),
                                },
                                singular: sing1
                                    || r23.sine < sing_tol
                                    || wsin2 < sing_tol * sing_tol,
                            });
                        }
                    }
                }
                Structure::ThreeParallel => {
                    let r_l1 = mul_rz(r0, c1);
                    let e4 = r_l1 * g.a2 * g.s23;
                    let z6 = rt_r6t.column(2).into_owned();
                    let r5 = wrist_roots(g, e4.dot(&z6), clamp);
                    if r5.n == 0 {
                        set.miss(r5.short, "the orientation is outside the wrist's range");
                        continue;
                    }
                    let k6 = rt_r6t.transpose() * e4;
                    for &c5 in &r5.cs[..r5.n] {
                        let gv = g.r5.transpose() * rz_t(c5, &g.b);
                        let c6 = planar_angle(&k6, &gv).unwrap_or_else(|| Cs::of(theta_ref[5]));
                        let (l5, l6) = (set.lane(c5), set.lane(c6));
                        let rot = |c: Cs| {
                            crate::ik::chain::Iso::from_parts(
                                nalgebra::Translation3::identity(),
                                nalgebra::Rotation3::from_matrix_unchecked(mul_rz(
                                    &Matrix3::identity(),
                                    c,
                                )),
                            )
                        };
                        let t_target = crate::ik::chain::Iso::from_parts(
                            nalgebra::Translation3::from(target.position),
                            nalgebra::Rotation3::from_matrix_unchecked(*rt),
                        );
                        let l4 = t_target
                            * g.c6_inv
                            * rot(Cs { c: c6.c, s: -c6.s })
                            * g.c5_inv
                            * rot(Cs { c: c5.c, s: -c5.s })
                            * g.c4_inv;
                        let w_f1 = g
                            .c0_inv
                            .transform_point(&Point3::from(l4.translation.vector));
                        let u = g.ra.transpose() * (rz_t(c1, &w_f1.coords) - g.ta);
                        let (r23, th2, short) = arm_roots(g, &u, clamp);
                        if r23.n == 0 {
                            set.miss(short, "the wrist is outside the reach of the arm");
                            continue;
                        }
                        let v5 = g.r4 * rz(c5, &g.a6);
                        let wsin2 = v5.xy().norm_squared();
                        for k in 0..r23.n {
                            let phi = r23.cs[k];
                            let c2 = th2[k];
                            let c3 = Cs {
                                c: phi.c,
                                s: g.s2 * phi.s,
                            };
                            let r_f4 = mul_rz(&(r_l1 * g.ra), c2.add(phi)) * g.r23;
                            let m4 = r_f4.transpose() * l4.rotation.matrix();
                            let c4 = Cs {
                                c: m4[(0, 0)],
                                s: m4[(1, 0)],
                            };
                            let lane = [l1, set.lane(c2), set.lane(c3), set.lane(c4), l5, l6];
                            set.push(Raw {
                                lane,
                                config: Configuration {
                                    shoulder,
                                    elbow: self.elbow(phi, side),
                                    wrist: self.wrist(&v5),
                                },
                                singular: sing1
                                    || r23.sine < sing_tol
                                    || wsin2 < sing_tol * sing_tol,
                            });
                        }
                    }
                }
            }
        }
        set
    }

    /// Elbow flag of the planar root `φ` on the shoulder side `side` (see [`Elbow`]).
    fn elbow(&self, phi: Cs, side: f64) -> Elbow {
        let g = &self.g;
        let cr = cross2(&g.t2, &rz(phi, &g.v));
        let side_sign = if side >= 0.0 { 1.0 } else { -1.0 };
        if -cr * side_sign * g.up_sign >= 0.0 {
            Elbow::Up
        } else {
            Elbow::Down
        }
    }

    /// Wrist flag from axis 6 in the link-4 frame (see [`Wrist`]).
    fn wrist(&self, v5: &Vector3<f64>) -> Wrist {
        let z5 = self.g.r4.column(2);
        let triple = -v5.y * z5.x + v5.x * z5.y;
        if triple * self.g.wrist_sign >= 0.0 {
            Wrist::NoFlip
        } else {
            Wrist::Flip
        }
    }
}

/// The distinct joint rotations of the raw solutions, per lane: the atan2 of each (cos, sin), four at a time
/// (`wide`'s vector atan2, Agner Fog's vector class library algorithm: a few ulp, and several times faster than the
/// scalar library call).
pub(super) fn angles(raw: &RawSet) -> [f64; LANES] {
    let mut out = [0.0; LANES];
    let k = raw.nl.div_ceil(4).min(LANES / 4);
    for c in 0..k {
        let r = 4 * c..4 * c + 4;
        let y = f64x4::from([
            raw.ls[r.start],
            raw.ls[r.start + 1],
            raw.ls[r.start + 2],
            raw.ls[r.start + 3],
        ]);
        let x = f64x4::from([
            raw.lc[r.start],
            raw.lc[r.start + 1],
            raw.lc[r.start + 2],
            raw.lc[r.start + 3],
        ]);
        out[r].copy_from_slice(&y.atan2(x).to_array());
    }
    out
}
