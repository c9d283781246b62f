//! A linearly implicit method for the stiff drop: the Rosenbrock-W method
//! ROS34PW2 with an embedded error estimate, a cubic Hermite dense output
//! and a Jacobian that may be any approximation, in particular the cheap
//! low-rank "stiff part only" approximation [`LowRank`] that the machine
//! builds from its backup-bearing contacts.
//!
//! # The method
//!
//! ROS34PW2 of Rang & Angermann, *New Rosenbrock W-methods of order 3 for
//! partial differential algebraic equations of index 1*, BIT Numer. Math.
//! 45 (2005) 761-787: four stages, order 3 with an embedded method of
//! order 2, L-stable, stiffly accurate, and a **W-method**: its order
//! conditions hold for an *arbitrary* matrix `A` in place of the Jacobian
//! (Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.
//! 1996, sec. IV.7, "W-methods"; Steihaug & Wolfbrandt 1979). A step from
//! `(t, y)` with step `h` solves, for `i = 1..4`,
//! ```text
//! (I - h gamma A) k_i = h f(t + alpha_i h, y + sum_{j<i} alpha_ij k_j) + h A sum_{j<i} gamma_ij k_j
//! y_new = y + sum b_i k_i,     error estimate  sum (b_i - bhat_i) k_i
//! ```
//! implemented in the equivalent form without products by `A` (Hairer &
//! Wanner, IV.7, eq. (7.25)-(7.27)): with `Gamma = (gamma_ij)` (diagonal
//! `gamma`), `u_i = sum_j gamma_ij k_j`, `a = alpha Gamma^-1`,
//! `c = diag(1/gamma) - Gamma^-1`, `m = b Gamma^-1`,
//! ```text
//! (1/(h gamma) I - A) u_i = f(t + alpha_i h, y + sum_{j<i} a_ij u_j) + sum_{j<i} (c_ij / h) u_j
//! ```
//! The explicit time dependence `df/dt` is not used: that is the W-method
//! applied to the autonomised system with a zero `t` column in `A`, so the
//! order is kept. The coefficients are checked against the W-method order
//! conditions up to order 3 (and the embedded method's to order 2) in the
//! tests, and the observed convergence order is measured with the exact
//! Jacobian, with `A = 0` and on the stiff Prothero-Robinson and Van der
//! Pol problems.
//!
//! Because any `A` keeps the order, `A` needs to capture only the stiff
//! part of the Jacobian, for stability. For the dropped rotor that is the
//! contacts: the regularised friction on the light inner race (eigenvalue
//! about `mu' N R^2 / J_race ~ 1e5 1/s`), the contact damping and stiffness
//! on the housing and the rotor plane. They depend on the state only through
//! a few local kinematic quantities per bearing and act only through a few
//! local generalised forces, so `A = U V^T` with `U`, `V` of `n x m`, `m`
//! a few per bearing in contact ([`LowRank`]). The linear system is then
//! solved by the Sherman-Morrison-Woodbury formula,
//! ```text
//! (s I - U V^T)^-1 r = (r + U (s I_m - V^T U)^-1 V^T r) / s,     s = 1/(h gamma)
//! ```
//! at `O(n m)` per stage and `O(m^3)` per step. A system without such a
//! factorisation gets the dense Jacobian ([`OdeSystem::jacobian`]) and an
//! LU decomposition.
//!
//! # Dense output
//!
//! The cubic Hermite interpolant through `(t, y, f(t, y))` and
//! `(t + h, y_new, f(t + h, y_new))`, third order like the method (local
//! interpolation error `O(h^4)`); `f(t + h, y_new)` is the next step's first
//! stage, so it costs nothing extra.
//!
//! # Step control
//!
//! Weighted RMS error norm as [`crate::Dopri5`]; PI controller
//! `h_new = h clamp(0.9 err^(-0.7/3) err_old^(0.4/3), 0.2, 5)` (Hairer &
//! Wanner, IV.8, with the embedded order 2), no growth after a rejection.
//! The Jacobian approximation is rebuilt every
//! [`RosenbrockW::jacobian_reuse_steps`] accepted steps and after a rejected
//! attempt on a state it was not built at (a W-method may keep it: only
//! stability depends on it).

use super::{
    check_step_limit, check_tolerances, step_after_accept, Attempts, DenseStepper, InitialStep,
    IntegratorError, Landing, LowRank, OdeSystem, StepStats, Tolerances,
};

/// ROS34PW2's `gamma` (Rang & Angermann 2005, table 4.1).
#[allow(clippy::excessive_precision)] // the digits as published
pub const GAMMA: f64 = 4.358_665_215_084_590_0e-1;
/// `alpha_ij` (strictly lower triangular, row `i`).
#[allow(clippy::excessive_precision)] // the digits as published
pub const ALPHA: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
    [
        8.445_706_001_536_942_3e-1,
        -1.129_906_423_648_418_5e-1,
        0.0,
        0.0,
    ],
    [0.0, 0.0, 1.0, 0.0],
];
/// `gamma_ij` below the diagonal (the diagonal is [`GAMMA`]).
#[allow(clippy::excessive_precision)] // the digits as published
pub const GAMMA_LOWER: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [-8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
    [
        -9.033_805_701_304_408_2e-1,
        5.418_067_238_809_532_6e-2,
        0.0,
        0.0,
    ],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021_4e-1,
        0.0,
    ],
];
/// Weights `b_i` of the order-3 solution.
#[allow(clippy::excessive_precision)] // the digits as published
pub const B: [f64; 4] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102_0,
    4.358_665_215_084_590_0e-1,
];
/// Weights `bhat_i` of the embedded order-2 solution.
#[allow(clippy::excessive_precision)] // the digits as published
pub const B_HAT: [f64; 4] = [
    3.781_090_314_581_936_9e-1,
    -9.604_229_221_242_317_8e-2,
    0.5,
    2.179_332_607_542_295_0e-1,
];

const STAGES: usize = 4;

/// Default of [`RosenbrockW::jacobian_reuse_steps`]: on the default-rig drop
/// a Jacobian kept for 3 steps costs 2 % more steps and saves about a fifth
/// of the work. (Kept for 6 steps it costs another 1 % more steps there for
/// 3 % fewer instructions, but the dense Jacobian of a fast-changing stiff
/// problem then costs 11 % more steps: Van der Pol of the tests at 1e-8,
/// 21.6 k against 19.5 k.)
pub const DEFAULT_JACOBIAN_REUSE_STEPS: u32 = 3;

/// Which Jacobian approximation the stepper uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JacobianKind {
    /// The system's [`OdeSystem::stiff_jacobian`] when it provides one,
    /// else the dense [`OdeSystem::jacobian`].
    Auto,
    /// Always the dense [`OdeSystem::jacobian`] (exact Rosenbrock).
    Dense,
    /// `A = 0`: the method is then explicit (for tests of the W property).
    Zero,
}

/// What the iteration matrix `s I - A` of the current step is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Factor {
    /// `A = 0`: `s I`.
    Identity,
    /// Woodbury: [`Lu`] of `s I_m - V^T U`.
    LowRank,
    /// [`Lu`] of `s I - J`.
    Dense,
}

/// [`invert`] for a fixed size `N` (the usual ranks: 3 with one bearing in
/// contact, 6 with two), on arrays, so that the compiler unrolls the row
/// operations; the same arithmetic in the same order.
fn invert_fixed<const N: usize>(a: &[f64], inv: &mut Vec<f64>) -> bool {
    let mut am = [[0.0; N]; N];
    let mut im = [[0.0; N]; N];
    for i in 0..N {
        am[i].copy_from_slice(&a[i * N..(i + 1) * N]);
        im[i][i] = 1.0;
    }
    for k in 0..N {
        let (mut p, mut best) = (k, am[k][k].abs());
        for (i, row) in am.iter().enumerate().skip(k + 1) {
            if row[k].abs() > best {
                (p, best) = (i, row[k].abs());
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        am.swap(k, p);
        im.swap(k, p);
        let d = 1.0 / am[k][k];
        am[k].iter_mut().for_each(|x| *x *= d);
        im[k].iter_mut().for_each(|x| *x *= d);
        let (pa, pi) = (am[k], im[k]);
        for (i, (ra, ri)) in am.iter_mut().zip(im.iter_mut()).enumerate() {
            let f = ra[k];
            if i == k || f == 0.0 {
                continue;
            }
            for (x, y) in ra.iter_mut().zip(pa.iter()) {
                *x -= f * y;
            }
            for (x, y) in ri.iter_mut().zip(pi.iter()) {
                *x -= f * y;
            }
        }
    }
    inv.clear();
    inv.extend(im.iter().flatten());
    true
}

/// Inverts the `m x m` row-major matrix in `a` (destroyed) into `inv` by
/// Gauss-Jordan elimination with partial pivoting; `false` if singular.
/// (The inverse, so that each of a step's four small solves is a
/// matrix-vector product.) `pivot` is scratch for the pivot rows.
fn invert(a: &mut [f64], inv: &mut Vec<f64>, pivot: &mut Vec<f64>, m: usize) -> bool {
    match m {
        3 => return invert_fixed::<3>(a, inv),
        6 => return invert_fixed::<6>(a, inv),
        _ => {}
    }
    inv.clear();
    inv.resize(m * m, 0.0);
    pivot.resize(2 * m, 0.0);
    for i in 0..m {
        inv[i * m + i] = 1.0;
    }
    let a = &mut a[..m * m];
    let (pa, pi) = pivot.split_at_mut(m);
    for k in 0..m {
        let (mut p, mut best) = (k, a[k * m + k].abs());
        for i in k + 1..m {
            if a[i * m + k].abs() > best {
                (p, best) = (i, a[i * m + k].abs());
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        if p != k {
            for j in 0..m {
                a.swap(k * m + j, p * m + j);
                inv.swap(k * m + j, p * m + j);
            }
        }
        let d = 1.0 / a[k * m + k];
        for j in 0..m {
            a[k * m + j] *= d;
            inv[k * m + j] *= d;
        }
        // The other rows minus their multiple of the pivot row (a copy,
        // so that the row loops run over plain slices).
        pa.copy_from_slice(&a[k * m..(k + 1) * m]);
        pi.copy_from_slice(&inv[k * m..(k + 1) * m]);
        for (i, (ra, ri)) in a
            .chunks_exact_mut(m)
            .zip(inv.chunks_exact_mut(m))
            .enumerate()
        {
            let f = ra[k];
            if i == k || f == 0.0 {
                continue;
            }
            for (x, y) in ra.iter_mut().zip(pa.iter()) {
                *x -= f * y;
            }
            for (x, y) in ri.iter_mut().zip(pi.iter()) {
                *x -= f * y;
            }
        }
    }
    true
}

/// LU decomposition with partial pivoting of a small dense matrix, in a
/// reused buffer (no allocation per step).
#[derive(Debug, Clone, Default)]
struct Lu {
    n: usize,
    /// Row-major; `L` (unit diagonal) below, `U` on and above the diagonal.
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl Lu {
    /// Factors the matrix in `self.a` (`n x n`, row-major); `false` if it
    /// is singular.
    fn factor(&mut self, n: usize) -> bool {
        self.n = n;
        self.piv.resize(n, 0);
        let a = &mut self.a[..n * n];
        for k in 0..n {
            let (mut p, mut best) = (k, a[k * n + k].abs());
            for i in k + 1..n {
                if a[i * n + k].abs() > best {
                    (p, best) = (i, a[i * n + k].abs());
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            let inv = 1.0 / a[k * n + k];
            let (top, bottom) = a.split_at_mut((k + 1) * n);
            let pivot_row = &top[k * n + k + 1..(k + 1) * n];
            for row in bottom.chunks_exact_mut(n) {
                let l = row[k] * inv;
                row[k] = l;
                if l != 0.0 {
                    for (x, p) in row[k + 1..].iter_mut().zip(pivot_row) {
                        *x -= l * p;
                    }
                }
            }
        }
        true
    }

    /// Solves in place with the factors.
    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.a[..n * n];
        let b = &mut b[..n];
        for (k, &p) in self.piv[..n].iter().enumerate() {
            b.swap(k, p);
        }
        for i in 1..n {
            let (done, rest) = b.split_at_mut(i);
            let row = &a[i * n..i * n + i];
            rest[0] -= row.iter().zip(done.iter()).map(|(x, y)| x * y).sum::<f64>();
        }
        for i in (0..n).rev() {
            let (head, tail) = b.split_at_mut(i + 1);
            let row = &a[i * n + i + 1..(i + 1) * n];
            let s: f64 = row.iter().zip(tail.iter()).map(|(x, y)| x * y).sum();
            head[i] = (head[i] - s) / a[i * n + i];
        }
    }
}

/// The transformed coefficients (Hairer & Wanner IV.7, (7.25)-(7.27)).
#[derive(Debug, Clone, Copy)]
struct Transformed {
    a: [[f64; STAGES]; STAGES],
    c: [[f64; STAGES]; STAGES],
    m: [f64; STAGES],
    e: [f64; STAGES],
    alpha: [f64; STAGES],
}

impl Transformed {
    #[allow(clippy::needless_range_loop)] // matrix algebra, indexed as written
    fn of_ros34pw2() -> Self {
        // Gamma (lower triangular with GAMMA on the diagonal) and its inverse.
        let mut g = [[0.0; STAGES]; STAGES];
        for i in 0..STAGES {
            g[i][..i].copy_from_slice(&GAMMA_LOWER[i][..i]);
            g[i][i] = GAMMA;
        }
        let mut gi = [[0.0; STAGES]; STAGES];
        for col in 0..STAGES {
            // Forward substitution for column `col` of Gamma^-1.
            for i in 0..STAGES {
                let mut s = if i == col { 1.0 } else { 0.0 };
                for k in 0..i {
                    s -= g[i][k] * gi[k][col];
                }
                gi[i][col] = s / g[i][i];
            }
        }
        let mut t = Transformed {
            a: [[0.0; STAGES]; STAGES],
            c: [[0.0; STAGES]; STAGES],
            m: [0.0; STAGES],
            e: [0.0; STAGES],
            alpha: [0.0; STAGES],
        };
        for i in 0..STAGES {
            t.alpha[i] = ALPHA[i].iter().sum();
            for j in 0..STAGES {
                t.a[i][j] = (0..STAGES).map(|k| ALPHA[i][k] * gi[k][j]).sum();
                t.c[i][j] = if i == j { 1.0 / GAMMA } else { 0.0 } - gi[i][j];
            }
        }
        for j in 0..STAGES {
            t.m[j] = (0..STAGES).map(|k| B[k] * gi[k][j]).sum();
            t.e[j] = (0..STAGES).map(|k| (B[k] - B_HAT[k]) * gi[k][j]).sum();
        }
        t
    }
}

/// The ROS34PW2 Rosenbrock-W stepper (see the module docs).
#[derive(Debug, Clone)]
pub struct RosenbrockW {
    tol: Tolerances,
    /// The absolute tolerance of every state (`tol.atol` expanded), so
    /// that the error norm's loop carries no branch.
    atol: Vec<f64>,
    /// Largest step allowed, s.
    pub h_max: f64,
    /// Maximum number of attempts per [`DenseStepper::step`] call.
    pub max_steps: u64,
    /// The Jacobian approximation used.
    pub jacobian: JacobianKind,
    coef: Transformed,
    t: f64,
    t_old: f64,
    h: f64,
    err_old: f64,
    y: Vec<f64>,
    y_old: Vec<f64>,
    y_new: Vec<f64>,
    y_stage: Vec<f64>,
    /// f(t, y) and f at the start of the last step.
    f: Vec<f64>,
    f_old: Vec<f64>,
    u: [Vec<f64>; STAGES],
    rhs: Vec<f64>,
    low_rank: LowRank,
    /// `V^T U` of the low-rank approximation (row-major `m x m`).
    vtu: Vec<f64>,
    dense: Vec<f64>,
    lu: Lu,
    /// Accepted steps since the approximation was built.
    steps_since_jacobian: u32,
    /// The approximation is rebuilt after this many accepted steps (and
    /// after a rejected attempt on a state it was not built at); 1 rebuilds
    /// it every step. Any value keeps the order (a W-method); larger values
    /// save work where `A` changes slowly. Default
    /// [`DEFAULT_JACOBIAN_REUSE_STEPS`].
    pub jacobian_reuse_steps: u32,
    /// The approximation is of the current `y` (not rebuilt on rejection).
    jac_fresh: bool,
    use_low_rank: bool,
    vt: Vec<f64>,
    /// `(s I_m - V^T U)^-1` of the current step (row-major).
    inv: Vec<f64>,
    /// Scratch of [`invert`].
    pivot: Vec<f64>,
    stats: StepStats,
    jacobians: u64,
    started: bool,
}

impl RosenbrockW {
    /// A stepper for `dim` states with tolerances `tol` and step limit
    /// `h_max` (s). Call [`DenseStepper::restart`] before the first step.
    pub fn new(dim: usize, tol: Tolerances, h_max: f64) -> Result<Self, IntegratorError> {
        check_tolerances(&tol, dim)?;
        check_step_limit(h_max)?;
        let v = || vec![0.0; dim];
        Ok(RosenbrockW {
            atol: (0..dim).map(|i| tol.weight(i, 0.0, 0.0)).collect(),
            tol,
            h_max,
            max_steps: u64::MAX,
            jacobian: JacobianKind::Auto,
            coef: Transformed::of_ros34pw2(),
            t: 0.0,
            t_old: 0.0,
            h: 0.0,
            err_old: 1e-4,
            y: v(),
            y_old: v(),
            y_new: v(),
            y_stage: v(),
            f: v(),
            f_old: v(),
            u: [v(), v(), v(), v()],
            rhs: v(),
            low_rank: LowRank::new(dim),
            vtu: Vec::new(),
            dense: Vec::new(),
            lu: Lu::default(),
            steps_since_jacobian: 0,
            jacobian_reuse_steps: DEFAULT_JACOBIAN_REUSE_STEPS,
            jac_fresh: false,
            use_low_rank: false,
            vt: Vec::new(),
            inv: Vec::new(),
            pivot: Vec::new(),
            stats: StepStats::default(),
            jacobians: 0,
            started: false,
        })
    }

    /// The same stepper with another Jacobian approximation.
    pub fn with_jacobian(mut self, kind: JacobianKind) -> Self {
        self.jacobian = kind;
        self
    }

    /// The tolerances.
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }

    /// Other tolerances, from the next step on.
    pub fn set_tolerances(&mut self, tol: Tolerances) -> Result<(), IntegratorError> {
        check_tolerances(&tol, self.y.len())?;
        self.atol = (0..self.y.len()).map(|i| tol.weight(i, 0.0, 0.0)).collect();
        self.tol = tol;
        Ok(())
    }

    /// Jacobian approximations built so far.
    pub fn jacobian_count(&self) -> u64 {
        self.jacobians
    }

    /// Rank of the last low-rank approximation (0 if dense or none).
    pub fn last_rank(&self) -> usize {
        if self.use_low_rank {
            self.low_rank.rank()
        } else {
            0
        }
    }

    /// Initial step size ([`InitialStep::step`] of the embedded order-2 method),
    /// using `f = f(t, y)`.
    fn initial_step<S: OdeSystem>(&mut self, system: &mut S) -> f64 {
        let start = InitialStep {
            tol: &self.tol,
            t: self.t,
            y: &self.y,
            f0: &self.f,
            order: 2,
            h_max: self.h_max,
        };
        start.step(system, &mut self.y_stage, &mut self.rhs, &mut self.stats)
    }

    /// Builds the Jacobian approximation at `(t, y)`.
    fn build_jacobian<S: OdeSystem>(&mut self, system: &mut S) {
        let n = self.y.len();
        self.jacobians += 1;
        self.use_low_rank = false;
        match self.jacobian {
            JacobianKind::Zero => {
                self.low_rank.clear();
                self.use_low_rank = true;
            }
            JacobianKind::Auto | JacobianKind::Dense => {
                if self.jacobian == JacobianKind::Auto {
                    self.low_rank.clear();
                    if system.stiff_jacobian(self.t, &self.y, &mut self.low_rank) {
                        self.use_low_rank = true;
                    }
                }
                if !self.use_low_rank {
                    self.dense.resize(n * n, 0.0);
                    system.jacobian(self.t, &self.y, &mut self.dense);
                    self.stats.evaluations += n as u64 + 1;
                }
            }
        }
        if self.use_low_rank {
            let lr = &self.low_rank;
            let m = lr.rank();
            self.vtu.resize(m * m, 0.0);
            for j in 0..m {
                let uj = lr.u_col(j);
                for i in 0..m {
                    self.vtu[i * m + j] = lr.v_dot(i, uj);
                }
            }
        }
        self.jac_fresh = true;
        self.steps_since_jacobian = 0;
    }

    /// One attempt of a step of size `h` from `(t, y)` into `y_new`: the
    /// error norm (infinite if the result is not finite), `None` if the
    /// iteration matrix is singular.
    fn attempt<S: OdeSystem>(&mut self, system: &mut S, h: f64) -> Option<f64> {
        let n = self.y.len();
        if !self.jac_fresh {
            self.build_jacobian(system);
        }
        let s = 1.0 / (h * GAMMA);
        let factor = self.factor(s)?;
        let t = self.t;
        let coef = self.coef;
        for i in 0..STAGES {
            // Stage argument and right-hand side; the sums over the earlier
            // stages in one pass each (re-sliced to `n`: no bounds checks).
            let mut rhs = std::mem::take(&mut self.rhs);
            {
                let (done, _) = self.u.split_at(i);
                let u: [&[f64]; STAGES - 1] =
                    std::array::from_fn(|j| done.get(j).map_or(&[][..], |u| &u[..n]));
                let (y, ys) = (&self.y[..n], &mut self.y_stage[..n]);
                let a = coef.a[i];
                match i {
                    0 => rhs.copy_from_slice(&self.f),
                    1 => {
                        for k in 0..n {
                            ys[k] = y[k] + a[0] * u[0][k];
                        }
                    }
                    2 => {
                        for k in 0..n {
                            ys[k] = y[k] + a[0] * u[0][k] + a[1] * u[1][k];
                        }
                    }
                    _ => {
                        for k in 0..n {
                            ys[k] = y[k] + a[0] * u[0][k] + a[1] * u[1][k] + a[2] * u[2][k];
                        }
                    }
                }
                if i > 0 {
                    system.rhs(t + coef.alpha[i] * h, ys, &mut rhs);
                    self.stats.evaluations += 1;
                }
                let c = coef.c[i].map(|c| c / h);
                let r = &mut rhs[..n];
                match i {
                    0 => {}
                    1 => {
                        for k in 0..n {
                            r[k] += c[0] * u[0][k];
                        }
                    }
                    2 => {
                        for k in 0..n {
                            r[k] = r[k] + c[0] * u[0][k] + c[1] * u[1][k];
                        }
                    }
                    _ => {
                        for k in 0..n {
                            r[k] = r[k] + c[0] * u[0][k] + c[1] * u[1][k] + c[2] * u[2][k];
                        }
                    }
                }
            }
            self.solve(factor, s, &mut rhs);
            std::mem::swap(&mut self.u[i], &mut rhs);
            self.rhs = rhs;
        }
        let (m, e) = (coef.m, coef.e);
        let [u0, u1, u2, u3] = &self.u;
        let (u0, u1, u2, u3) = (&u0[..n], &u1[..n], &u2[..n], &u3[..n]);
        let (y, y_new, atol) = (&self.y[..n], &mut self.y_new[..n], &self.atol[..n]);
        let rtol = self.tol.rtol;
        let mut err = 0.0;
        let mut finite = true;
        for k in 0..n {
            let yn = y[k] + m[0] * u0[k] + m[1] * u1[k] + m[2] * u2[k] + m[3] * u3[k];
            let ek = e[0] * u0[k] + e[1] * u1[k] + e[2] * u2[k] + e[3] * u3[k];
            y_new[k] = yn;
            let sk = atol[k] + rtol * y[k].abs().max(yn.abs());
            err += (ek / sk) * (ek / sk);
            finite &= yn.is_finite();
        }
        let err = (err / n as f64).sqrt();
        Some(if finite { err } else { f64::INFINITY })
    }

    /// Accepts `y_new` at `t_new` (evaluating `f` there: the dense output's
    /// end slope and the next step's first stage).
    fn accept<S: OdeSystem>(&mut self, system: &mut S, t_new: f64) {
        std::mem::swap(&mut self.y_old, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.y_new);
        std::mem::swap(&mut self.f_old, &mut self.f);
        system.rhs(t_new, &self.y, &mut self.f);
        self.stats.evaluations += 1;
        self.t_old = self.t;
        self.t = t_new;
        self.stats.accepted += 1;
        self.steps_since_jacobian += 1;
    }

    /// One step of exactly `h` without error control (for convergence
    /// studies: the observed order of the method); returns the error
    /// estimate's norm. The Jacobian approximation is rebuilt as in
    /// [`DenseStepper::step`].
    pub fn step_fixed<S: OdeSystem>(
        &mut self,
        system: &mut S,
        h: f64,
    ) -> Result<f64, IntegratorError> {
        if !self.started {
            let y = self.y.clone();
            self.restart(system, self.t, &y);
        }
        if self.steps_since_jacobian >= self.jacobian_reuse_steps.max(1) {
            self.jac_fresh = false;
        }
        let err = self
            .attempt(system, h)
            .ok_or(IntegratorError::StepTooSmall { t: self.t, h })?;
        if !err.is_finite() {
            return Err(IntegratorError::NotFinite { t: self.t });
        }
        self.accept(system, self.t + h);
        Ok(err)
    }

    /// Factors `s I - A` for `s = 1/(h gamma)`; `None` if singular.
    fn factor(&mut self, s: f64) -> Option<Factor> {
        let n = self.y.len();
        if self.use_low_rank {
            let m = self.low_rank.rank();
            if m == 0 {
                return Some(Factor::Identity);
            }
            self.lu.a.resize(m * m, 0.0);
            for (a, v) in self.lu.a.iter_mut().zip(&self.vtu) {
                *a = -v;
            }
            for i in 0..m {
                self.lu.a[i * m + i] += s;
            }
            invert(&mut self.lu.a, &mut self.inv, &mut self.pivot, m).then_some(Factor::LowRank)
        } else {
            self.lu.a.resize(n * n, 0.0);
            for i in 0..n {
                for j in 0..n {
                    self.lu.a[i * n + j] = -self.dense[j * n + i];
                }
                self.lu.a[i * n + i] += s;
            }
            self.lu.factor(n).then_some(Factor::Dense)
        }
    }

    /// Solves `(s I - A) x = r` in place.
    fn solve(&mut self, factor: Factor, s: f64, r: &mut [f64]) {
        let inv_s = 1.0 / s;
        match factor {
            Factor::Identity => r.iter_mut().for_each(|x| *x *= inv_s),
            Factor::LowRank => {
                // (s I - U V^T)^-1 r = (r + U (s I_m - V^T U)^-1 V^T r) / s.
                let lr = &self.low_rank;
                let m = lr.rank();
                self.vt.resize(m, 0.0);
                for (k, z) in self.vt.iter_mut().enumerate() {
                    *z = lr.v_dot(k, r);
                }
                let r = &mut r[..lr.n];
                let chunks = lr.u.chunks_exact(lr.n).zip(&lr.u_range);
                for (k, (u, range)) in chunks.enumerate() {
                    let row = &self.inv[k * m..(k + 1) * m];
                    let zk: f64 = row.iter().zip(&self.vt).map(|(a, b)| a * b).sum();
                    for (x, u) in r[range.clone()].iter_mut().zip(&u[range.clone()]) {
                        *x += zk * u;
                    }
                }
                r.iter_mut().for_each(|x| *x *= inv_s);
            }
            Factor::Dense => self.lu.solve(r),
        }
    }
}

impl DenseStepper for RosenbrockW {
    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn t_prev(&self) -> f64 {
        self.t_old
    }

    fn restart<S: OdeSystem>(&mut self, system: &mut S, t: f64, y: &[f64]) {
        self.t = t;
        self.t_old = t;
        self.y.copy_from_slice(y);
        self.y_old.copy_from_slice(y);
        system.rhs(t, &self.y, &mut self.f);
        self.f_old.copy_from_slice(&self.f);
        self.stats.evaluations += 1;
        self.h = self.initial_step(system);
        self.err_old = 1e-4;
        self.jac_fresh = false;
        self.started = true;
    }

    /// After a jump of `f` (a held input changed): the new `f` at the
    /// current point, the step size, its controller and the Jacobian kept
    /// (an additive input does not change `df/dy`).
    fn resume<S: OdeSystem>(&mut self, system: &mut S) {
        if !self.started {
            let y = self.y.clone();
            self.restart(system, self.t, &y);
            return;
        }
        self.t_old = self.t;
        self.y_old.copy_from_slice(&self.y);
        system.rhs(self.t, &self.y, &mut self.f);
        self.f_old.copy_from_slice(&self.f);
        self.stats.evaluations += 1;
    }

    fn step<S: OdeSystem>(&mut self, system: &mut S, t_max: f64) -> Result<f64, IntegratorError> {
        const K: f64 = 3.0; // embedded order + 1
        if !self.started {
            let y = self.y.clone();
            self.restart(system, self.t, &y);
        }
        if self.steps_since_jacobian >= self.jacobian_reuse_steps.max(1) {
            self.jac_fresh = false;
        }
        let mut attempts = Attempts::new(self.max_steps);
        loop {
            attempts.next()?;
            let Some(Landing { h, last }) = Landing::of(self.t, t_max, self.h, self.h_max)? else {
                return Ok(self.t);
            };
            if !self.jac_fresh {
                self.build_jacobian(system);
            }
            let Some(err) = self.attempt(system, h) else {
                // Singular iteration matrix: a smaller step moves 1/(h gamma)
                // away from A's spectrum.
                attempts.reject(&mut self.stats);
                self.h = 0.5 * h;
                continue;
            };
            if !err.is_finite() {
                self.h = attempts.retry_not_finite(&mut self.stats, self.t, h)?;
                if self.steps_since_jacobian > 0 {
                    self.jac_fresh = false;
                }
                continue;
            }
            if err <= 1.0 {
                let fac = (0.9 * err.max(1e-10).powf(-0.7 / K) * self.err_old.powf(0.4 / K))
                    .clamp(0.2, 5.0);
                let h_next = attempts.limit_growth(h * fac, h);
                self.err_old = err.max(1e-4);
                let t_new = if last { t_max } else { self.t + h };
                self.accept(system, t_new);
                self.h = step_after_accept(last, h_next, self.h, self.h_max);
                return Ok(self.t);
            }
            attempts.reject(&mut self.stats);
            self.h = h * (0.9 * err.powf(-1.0 / K)).clamp(0.2, 1.0);
            if self.steps_since_jacobian > 0 {
                // An approximation from an earlier state: rebuild it here.
                self.jac_fresh = false;
            }
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_old;
        if h <= 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        // Cubic Hermite basis on theta in [0, 1].
        let th = (t - self.t_old) / h;
        let th2 = th * th;
        let th3 = th2 * th;
        let h00 = 2.0 * th3 - 3.0 * th2 + 1.0;
        let h10 = th3 - 2.0 * th2 + th;
        let h01 = -2.0 * th3 + 3.0 * th2;
        let h11 = th3 - th2;
        for (i, o) in out.iter_mut().enumerate() {
            *o =
                h00 * self.y_old[i] + h01 * self.y[i] + h * (h10 * self.f_old[i] + h11 * self.f[i]);
        }
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    /// Takes the new tolerances (a mismatch keeps the old ones).
    fn change_phase(&mut self, _stiff: bool, tol: &Tolerances) {
        let _ = self.set_tolerances(tol.clone());
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // order conditions, indexed as written
mod tests {
    use super::*;
    use crate::ode::{Method, Sampler, Stepper};

    /// `Gamma` with the diagonal, and `alpha`, as matrices.
    fn full_gamma() -> [[f64; 4]; 4] {
        let mut g = GAMMA_LOWER;
        for (i, row) in g.iter_mut().enumerate() {
            row[i] = GAMMA;
        }
        g
    }

    fn mat_vec(m: &[[f64; 4]; 4], v: &[f64; 4]) -> [f64; 4] {
        let mut o = [0.0; 4];
        for i in 0..4 {
            o[i] = (0..4).map(|j| m[i][j] * v[j]).sum();
        }
        o
    }

    fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
        (0..4).map(|i| a[i] * b[i]).sum()
    }

    /// The order conditions of W-methods (Hairer & Wanner II, sec. IV.7):
    /// trees whose nodes are `f` derivatives (weights `alpha_ij`) or the
    /// arbitrary matrix `A` (weights `gamma_ij`, diagonal included, zero in
    /// the exact solution). Order 3 for `b`, order 2 for `bhat`; stiffly
    /// accurate (`b` is the last row of `alpha + Gamma`) and L-stable
    /// (`R(inf) = 1 - b^T (alpha + Gamma)^-1 1 = 0`).
    #[test]
    fn coefficients_satisfy_the_w_method_order_conditions() {
        let g = full_gamma();
        let one = [1.0; 4];
        let alpha = mat_vec(&ALPHA, &one);
        let gs = mat_vec(&g, &one);
        let a_alpha = mat_vec(&ALPHA, &alpha);
        let a_g = mat_vec(&ALPHA, &gs);
        let g_alpha = mat_vec(&g, &alpha);
        let g_g = mat_vec(&g, &gs);
        let alpha2 = [0, 1, 2, 3].map(|i| alpha[i] * alpha[i]);
        let conditions = [
            ("sum b = 1", dot4(&B, &one) - 1.0),
            ("b.alpha = 1/2", dot4(&B, &alpha) - 0.5),
            ("b.Gamma 1 = 0", dot4(&B, &gs)),
            ("b.alpha^2 = 1/3", dot4(&B, &alpha2) - 1.0 / 3.0),
            ("b.alpha alpha = 1/6", dot4(&B, &a_alpha) - 1.0 / 6.0),
            ("b.alpha Gamma 1 = 0", dot4(&B, &a_g)),
            ("b.Gamma alpha = 0", dot4(&B, &g_alpha)),
            ("b.Gamma Gamma 1 = 0", dot4(&B, &g_g)),
            ("sum bhat = 1", dot4(&B_HAT, &one) - 1.0),
            ("bhat.alpha = 1/2", dot4(&B_HAT, &alpha) - 0.5),
            ("bhat.Gamma 1 = 0", dot4(&B_HAT, &gs)),
        ];
        for (name, residual) in conditions {
            assert!(residual.abs() < 1e-15, "{name}: {residual:e}");
        }
        // Not order 3 as an embedded method (a real error estimate).
        assert!((dot4(&B_HAT, &alpha2) - 1.0 / 3.0).abs() > 1e-3);
        for j in 0..4 {
            assert!(
                (B[j] - (ALPHA[3][j] + g[3][j])).abs() < 1e-15,
                "stiffly accurate"
            );
        }
        // R(inf) = 1 - b^T beta^-1 1, beta = alpha + Gamma (lower triangular).
        let mut beta = g;
        for i in 0..4 {
            for j in 0..4 {
                beta[i][j] += ALPHA[i][j];
            }
        }
        let mut x = [0.0; 4];
        for i in 0..4 {
            x[i] = (1.0 - (0..i).map(|j| beta[i][j] * x[j]).sum::<f64>()) / beta[i][i];
        }
        let r_inf = 1.0 - dot4(&B, &x);
        assert!(r_inf.abs() < 1e-14, "R(inf) = {r_inf:e}");
    }

    /// The Kepler problem on the unit circle, `q'' = -q / |q|^3`, exact
    /// solution `q = (cos t, sin t)`; its "stiff Jacobian" is an arbitrary
    /// rank-2 matrix, which a W-method must tolerate without losing order.
    struct Kepler;
    impl OdeSystem for Kepler {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
            dy[0] = y[2];
            dy[1] = y[3];
            dy[2] = -y[0] / r3;
            dy[3] = -y[1] / r3;
        }
        fn stiff_jacobian(&mut self, _t: f64, _y: &[f64], out: &mut LowRank) -> bool {
            out.push(&[0.0, 3.0, -1.0, 0.5], [(0, 1.0), (3, -2.0)]);
            out.push(&[2.0, 0.0, 0.0, -4.0], [(2, 1.5)]);
            true
        }
    }

    fn kepler_error(kind: JacobianKind, steps: usize) -> f64 {
        let t_end = 2.0;
        let h = t_end / steps as f64;
        let mut st = RosenbrockW::new(4, Tolerances::uniform(1.0, 1.0), 1.0)
            .unwrap()
            .with_jacobian(kind);
        st.restart(&mut Kepler, 0.0, &[1.0, 0.0, 0.0, 1.0]);
        for _ in 0..steps {
            st.step_fixed(&mut Kepler, h).unwrap();
        }
        let exact = [t_end.cos(), t_end.sin(), -t_end.sin(), t_end.cos()];
        (0..4)
            .map(|i| (st.y()[i] - exact[i]).abs())
            .fold(0.0, f64::max)
    }

    /// Observed order 3 at fixed steps with the exact Jacobian, with
    /// `A = 0` and with an unrelated `A` (the W property).
    #[test]
    fn observed_order_is_three_for_any_jacobian_approximation() {
        for kind in [JacobianKind::Dense, JacobianKind::Zero, JacobianKind::Auto] {
            let e: Vec<f64> = [200, 400, 800]
                .iter()
                .map(|&n| kepler_error(kind, n))
                .collect();
            let orders = [(e[0] / e[1]).log2(), (e[1] / e[2]).log2()];
            println!("{kind:?}: errors {e:?}, observed orders {orders:?}");
            for p in orders {
                assert!((2.8..3.3).contains(&p), "{kind:?}: order {p}");
            }
        }
    }

    /// Prothero-Robinson, `y' = lambda (y - g) + g'`, `g = sin t`,
    /// `lambda = -1e6`: the solution is `g`; an explicit method would need
    /// `|lambda| T / 3.3` (3e6) steps, this one a few hundred, with the
    /// dense Jacobian or the same `lambda` as a rank-1 `U V^T`.
    struct ProtheroRobinson {
        lambda: f64,
        low_rank: bool,
    }
    impl OdeSystem for ProtheroRobinson {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = self.lambda * (y[0] - t.sin()) + t.cos();
        }
        fn stiff_jacobian(&mut self, _t: f64, _y: &[f64], out: &mut LowRank) -> bool {
            if self.low_rank {
                out.push(&[self.lambda], [(0, 1.0)]);
            }
            self.low_rank
        }
    }

    #[test]
    fn prothero_robinson_is_solved_without_a_stiffness_step_limit() {
        for low_rank in [false, true] {
            let mut sys = ProtheroRobinson {
                lambda: -1e6,
                low_rank,
            };
            let mut st = RosenbrockW::new(1, Tolerances::uniform(1e-6, 1e-8), 1.0).unwrap();
            st.restart(&mut sys, 0.0, &[0.0]);
            let mut sampler = Sampler::new(0.0, 100.0);
            let mut worst = 0.0f64;
            let mut buf = [0.0];
            while st.t() < 10.0 {
                st.step(&mut sys, 10.0).unwrap();
                sampler.drain(&st, &mut buf, |_, t, y| {
                    worst = worst.max((y[0] - t.sin()).abs())
                });
            }
            let stats = st.stats();
            println!("low rank {low_rank}: worst error {worst:.2e} at 100 Hz, {stats:?}");
            assert_eq!(sampler.next, 1001);
            assert!(worst < 1e-5, "{worst}");
            assert!(stats.accepted < 1000, "{stats:?}");
        }
    }

    /// Van der Pol with `eps = 1e-6` (stiff relaxation oscillations),
    /// `y1' = y2`, `eps y2' = (1 - y1^2) y2 - y1` (Hairer & Wanner II,
    /// sec. IV.10): the result at `t = 2` converges to the tight-tolerance
    /// solution as the tolerance falls, at a step count far below the
    /// explicit limit (`~3.3 eps`, i.e. about 6e5 steps).
    struct VanDerPol(f64);
    impl OdeSystem for VanDerPol {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.0;
        }
    }

    fn van_der_pol(tol: f64) -> ([f64; 2], StepStats) {
        let mut sys = VanDerPol(1e-6);
        let mut st = RosenbrockW::new(2, Tolerances::uniform(tol, tol), 1.0).unwrap();
        st.restart(&mut sys, 0.0, &[2.0, -0.66]);
        while st.t() < 2.0 {
            st.step(&mut sys, 2.0).unwrap();
        }
        ([st.y()[0], st.y()[1]], st.stats())
    }

    #[test]
    fn stiff_van_der_pol_converges_with_the_tolerance() {
        let (reference, sr) = van_der_pol(1e-10);
        let mut last = f64::INFINITY;
        for tol in [1e-4, 1e-6, 1e-8] {
            let (y, s) = van_der_pol(tol);
            let e = (y[0] - reference[0]).abs();
            println!("tol {tol:e}: y1(2) = {:.10} (error {e:.2e}), {s:?}", y[0]);
            assert!(e < 100.0 * tol && e < last, "tol {tol}: {e}");
            assert!(s.accepted < 20_000, "{s:?}");
            last = e;
        }
        println!("reference y1(2) = {:.12}, {sr:?}", reference[0]);
        // On the upper slow branch at t = 2 (Hairer & Wanner II, sec. IV.10,
        // fig. 10.2, give y1(2) = 1.7061677...).
        assert!((reference[0] - 1.70617).abs() < 1e-5, "{}", reference[0]);
    }

    /// The Woodbury solve with `A = U V^T` is the dense solve with the same
    /// matrix: one step gives the same state.
    #[test]
    fn low_rank_and_dense_solves_agree() {
        struct Linear;
        impl OdeSystem for Linear {
            fn dim(&self) -> usize {
                3
            }
            fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
                // f = U V^T y + c(t), U V^T from `stiff_jacobian`.
                let mut a = [0.0; 3];
                let mut lr = LowRank::new(3);
                self.stiff_jacobian(t, y, &mut lr);
                lr.apply(y, &mut a);
                dy[0] = a[0] + t.cos();
                dy[1] = a[1] + 1.0;
                dy[2] = a[2];
            }
            fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) {
                let mut lr = LowRank::new(3);
                self.stiff_jacobian(t, y, &mut lr);
                jac.copy_from_slice(&lr.to_dense());
            }
            fn stiff_jacobian(&mut self, _t: f64, _y: &[f64], out: &mut LowRank) -> bool {
                out.push(&[-1e4, 50.0, 0.0], [(0, 1.0), (1, 0.5)]);
                out.push(&[0.0, -3e3, 1.0], [(1, 1.0)]);
                out.push(&[2.0, 0.0, -7e5], [(2, 1.0), (0, 0.1)]);
                true
            }
        }
        let mut out = Vec::new();
        for kind in [JacobianKind::Auto, JacobianKind::Dense] {
            let mut st = RosenbrockW::new(3, Tolerances::uniform(1e-6, 1e-9), 1.0)
                .unwrap()
                .with_jacobian(kind);
            st.restart(&mut Linear, 0.0, &[1.0, -0.5, 0.25]);
            st.step_fixed(&mut Linear, 1e-3).unwrap();
            out.push(st.y().to_vec());
        }
        for i in 0..3 {
            assert!(
                (out[0][i] - out[1][i]).abs() < 1e-12 * (1.0 + out[1][i].abs()),
                "{out:?}"
            );
        }
    }

    /// The cubic Hermite dense output is third order: on a harmonic
    /// oscillator the sampled error between steps shrinks with the step.
    #[test]
    fn dense_output_is_accurate_between_steps() {
        struct Oscillator(f64);
        impl OdeSystem for Oscillator {
            fn dim(&self) -> usize {
                2
            }
            fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
                dy[0] = y[1];
                dy[1] = -self.0 * self.0 * y[0];
            }
        }
        let w = 2.0 * std::f64::consts::PI * 50.0;
        let worst = |steps: usize| {
            let mut sys = Oscillator(w);
            let mut st = RosenbrockW::new(2, Tolerances::uniform(1.0, 1.0), 1.0).unwrap();
            st.restart(&mut sys, 0.0, &[1.0, 0.0]);
            let h = 0.02 / steps as f64;
            let mut sampler = Sampler::new(0.0, 1e5);
            let mut buf = [0.0; 2];
            let mut worst = 0.0f64;
            for _ in 0..steps {
                st.step_fixed(&mut sys, h).unwrap();
                sampler.drain(&st, &mut buf, |_, t, y| {
                    worst = worst.max((y[0] - (w * t).cos()).abs())
                });
            }
            worst
        };
        let (e1, e2) = (worst(200), worst(400));
        println!("dense output: worst error {e1:.2e} (200 steps), {e2:.2e} (400 steps)");
        assert!(e1 < 1e-3 && (e1 / e2).log2() > 2.7, "{e1} {e2}");
    }

    /// The switching stepper runs Dopri5 until told that the system is
    /// stiff, then ROS34PW2 with the new tolerances.
    #[test]
    fn auto_switches_method_and_tolerances_at_the_phase_change() {
        let mut sys = ProtheroRobinson {
            lambda: -1e5,
            low_rank: true,
        };
        let mut st = Stepper::new(Method::Auto, 1, Tolerances::uniform(1e-6, 1e-9), 1.0).unwrap();
        st.restart(&mut sys, 0.0, &[0.0]);
        assert!(!st.is_stiff());
        st.step(&mut sys, 1e-4).unwrap();
        assert!(st.dopri5().stats().accepted > 0 && st.rosenbrock().stats().accepted == 0);
        let loose = Tolerances::uniform(1e-4, 1e-7);
        st.change_phase(true, &loose);
        let y = st.y().to_vec();
        st.restart(&mut sys, st.t(), &y);
        assert!(st.is_stiff());
        while st.t() < 1.0 {
            st.step(&mut sys, 1.0).unwrap();
        }
        assert_eq!(st.rosenbrock().tolerances(), &loose);
        assert!(st.rosenbrock().stats().accepted < 1000);
        assert!((st.y()[0] - 1.0f64.sin()).abs() < 1e-5);
        let fixed = Stepper::new(Method::Dopri5, 1, Tolerances::uniform(1e-6, 1e-9), 1.0).unwrap();
        let mut fixed = fixed;
        fixed.change_phase(true, &loose);
        fixed.restart(&mut sys, 0.0, &[0.0]);
        assert!(!fixed.is_stiff());
    }
}
