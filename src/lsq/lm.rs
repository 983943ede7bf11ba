//! The Levenberg–Marquardt loop and its factorization-reuse rules
//! (`docs/design.md`, "The least-squares engine").
//!
//! In: a [`Solver`], weighted [`Term`](crate::lsq::Term)s, the variables
//! `x` and [`Options`]. Out: `x` after the accepted steps and a [`Report`].
//!
//! Method: Madsen, Nielsen & Tingleff 2004, §3.2 (Algorithm 3.16), as in
//! the paper's §6: `μ0 = τ·max diag(JᵀWJ)`, gain ratio `ρ`,
//! `μ ← μ·max(1/3, 1−(2ρ−1)³)` on acceptance, `μ ← μν, ν ← 2ν` on
//! rejection; each step solves `(JᵀWJ + μI) δ = −JᵀWr` by sparse Cholesky
//! into the pattern's storage. A non-positive pivot (a numerically singular
//! system) is treated like a rejected step. Fixed variables are removed
//! from the system. The last trial point of a call is evaluated without
//! its Jacobian.
//!
//! Reuse: within one LM run (a driver's sequence of [`Solver::step`]s), a
//! factorization is reused while the weighted Jacobian and `μ` have not
//! moved ([`Options::reuse_factor`], `REUSE_DAMPING`): near a stationary
//! point that saves whole factorizations, and the normal matrix is then
//! not even assembled (one pass over the Jacobian gives the gradient and
//! the comparison). A new run never reuses an earlier run's factor, so a
//! result does not depend on what the solver solved before.

use std::time::Instant;

use faer::dyn_stack::MemStack;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::SparseColMatRef;
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Error, Result};
use crate::lsq::coupling::Layout;
use crate::lsq::pattern::Pattern;
use crate::lsq::{Options, Report, Solver, Timing, Weighted};

/// A reused factorization's damping may differ from the step's `μ` by at
/// most this fraction. The Frobenius norm does not see `μ` where it
/// matters, in the near-null space of `JᵀWJ` that the damping governs:
/// there a step at a stale, 3× larger `μ` creeps (measured on a wave-roof
/// panel: the energy stalled 1% above the fresh run's and the panel missed
/// convergence). LM moves `μ` by factors of 1/3 to 2, so this admits only
/// rounds where the damping holds still, e.g. at the residual floor of
/// [`Options::residual_damping`] — with one exception: a factorization may
/// serve one step at its own damping after LM lowered `μ` (by at most 3×).
/// That step is an LM step whose damping falls one round later; the next
/// refactors, so `μ` still falls at least 3× every two steps and cannot
/// creep. Measured: registration's benchmark panel 5 factorizations
/// instead of 6 (design side fixed: 6 instead of 8), the same final energy
/// to 7 digits; wave roof 1899 instead of 2158, L-err 5.6650e-6 as before
/// and every panel in as many iterations.
const REUSE_DAMPING: f64 = 0.1;

/// The most an accepted LM step lowers `μ` by (Madsen et al. 2004 §3.2:
/// `μ·max(1/3, 1 − (2ρ − 1)³)`); [`Solver::kept_damping`] relies on it.
const MAX_DAMPING_DECREASE: f64 = 3.0;

/// How many patterns a solver keeps.
const MAX_PATTERNS: usize = 4;

/// Where [`Solver::evaluate`] writes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Buffer {
    /// The linearization point.
    Current,
    /// A trial point that becomes the next linearization if accepted.
    Trial,
    /// A trial point after which no linearization follows in this call
    /// (a driver's single step): residuals only, ~20% of an evaluation saved.
    TrialResiduals,
}

/// One linearization: weighted energy and per-term energies.
struct Eval {
    energy: f64,
    terms: Vec<(String, f64)>,
}

impl Solver {
    /// Evaluate all terms at `x` into one of the buffers; returns the
    /// weighted energy and per-term energies, and sets the row weights.
    fn evaluate(&mut self, terms: &[Weighted], x: &[f64], into: Buffer) -> Eval {
        // The same terms give the current linearization's rows again: a
        // trial buffer's first fill takes that room at once instead of
        // doubling its way there (copies, and fresh pages, on a cold call).
        let (n_rows, n_entries) = (self.rows.len(), self.rows.entries());
        let out = match into {
            Buffer::Current => &mut self.rows,
            Buffer::Trial => &mut self.trial,
            Buffer::TrialResiduals => &mut self.trial_res,
        };
        out.clear();
        out.reserve(n_rows, n_entries);
        self.row_w.clear();
        self.row_w.reserve(n_rows);
        let mut energy = 0.0;
        let mut per = Vec::with_capacity(terms.len());
        for t in terms {
            let start = out.len();
            t.term.eval(x, out);
            let e = out.energy_from(start);
            self.row_w.resize(out.len(), t.weight);
            energy += t.weight * e;
            per.push((t.term.name().to_string(), e));
        }
        Eval { energy, terms: per }
    }

    pub(crate) fn run(&mut self, terms: &[Weighted], x: &mut [f64], o: &Options) -> Result<Report> {
        assert_eq!(x.len(), self.n_vars, "variable vector length");
        let mut rep = Report::default();
        let mut t = Timing::default();

        let t0 = Instant::now();
        let mut cur = self.evaluate(terms, x, Buffer::Current);
        t.evaluations += 1;
        let t_eval = t0.elapsed();
        if !cur.energy.is_finite() {
            return Err(Error::Numerical(
                "energy is not finite at the start point".into(),
            ));
        }

        let ts = Instant::now();
        let hit = self
            .patterns
            .iter()
            .position(|p| p.matches(&self.rows, self.coupling));
        // Same pattern as the previous call: the damping may continue.
        let rebuild = hit != Some(0);
        match hit {
            Some(0) => {}
            Some(i) => {
                let p = self.patterns.remove(i);
                self.patterns.insert(0, p);
            }
            None => {
                let layout = Layout {
                    grid: self.grid.as_ref(),
                    coupling: self.coupling,
                };
                let p = Pattern::build(&self.rows, &self.fixed, self.order.as_deref(), &layout)?;
                self.pattern_builds += 1;
                self.patterns.insert(0, p);
                self.patterns.truncate(MAX_PATTERNS);
            }
        }
        if !o.continue_damping {
            // A new LM run: factorizations of earlier runs are not reused
            // (a result must not depend on what the solver saw before).
            self.patterns.iter_mut().for_each(|p| p.factored = None);
        }
        {
            let p = &self.patterns[0];
            self.jtj.resize(p.st.row_idx.len(), 0.0);
            self.damped.resize(p.st.row_idx.len(), 0.0);
            self.grad.resize(p.free.len(), 0.0);
            self.delta.resize(p.free.len(), 0.0);
        }
        t.symbolic += ts.elapsed();
        let nf = self.grad.len();

        let ta = Instant::now();
        // Within one LM run a kept factorization may serve this step: then
        // the normal matrix is assembled only if it turns out not to. `μ`
        // continues from the previous call, so it is known before the matrix.
        let continued = o.continue_damping && !rebuild && self.last_mu.is_some();
        let may_keep = o.reuse_factor > 0.0 && continued && self.patterns[0].factored.is_some();
        if !may_keep {
            self.assemble_current();
        }
        t.assembly += t_eval + ta.elapsed();

        rep.energy.push(cur.energy);
        rep.terms.push(cur.terms.clone());

        // With a kept factorization, the scale of the matrix last assembled.
        let max_diag = self.patterns[0].max_diag;
        let mut mu = o.damping_factor * max_diag;
        if mu.is_nan() || mu <= 0.0 {
            mu = o.damping_factor.max(f64::MIN_POSITIVE);
        }
        if let (true, false, Some(m)) = (o.continue_damping, rebuild, self.last_mu) {
            // Never below what round-off allows relative to the matrix.
            mu = m.max(1e-3 * f64::EPSILON * max_diag);
        }
        if o.residual_damping > 0.0 {
            let wr = self
                .rows
                .res
                .iter()
                .zip(&self.row_w)
                .map(|(r, w)| (w * r).abs())
                .fold(0.0f64, f64::max);
            mu = mu.max(o.residual_damping * wr);
        }
        let ta = Instant::now();
        let mut change = None;
        if may_keep {
            change = self.linearize(self.kept_damping(mu).is_some());
        }
        t.assembly += ta.elapsed();
        let mut nu = 2.0f64;

        'outer: while rep.iterations < o.max_iterations {
            if cur.energy <= o.energy_threshold {
                rep.converged = true;
                break;
            }
            if rep.iterations > 0 {
                // Linearize at the accepted point (lazily: a driver's single
                // step never needs it).
                let ta = Instant::now();
                let may_keep = o.reuse_factor > 0.0 && self.kept_damping(mu).is_some();
                change = self.linearize(may_keep);
                t.assembly += ta.elapsed();
            }
            let gmax = self.grad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if gmax <= o.gradient_tolerance || nf == 0 {
                rep.converged = true;
                break;
            }
            // A reused factor gets one chance per linearization.
            let mut may_reuse = o.reuse_factor > 0.0;
            loop {
                // Factor JᵀWJ + μI, or keep the factor of a linearization
                // that differs from this one by at most `reuse_factor`.
                let close = may_reuse && change.is_some_and(|c| c <= o.reuse_factor);
                let kept = close.then(|| self.kept_damping(mu)).flatten();
                let reused = kept.is_some();
                if let Some(mu_kept) = kept.filter(|&m| m != mu) {
                    self.patterns[0].held = true;
                    mu = mu_kept;
                }
                may_reuse = false;
                if !reused && change.is_some() {
                    // The kept factor does not fit: the matrix is needed.
                    let ta = Instant::now();
                    self.assemble_current();
                    change = None;
                    t.assembly += ta.elapsed();
                }
                let tf = Instant::now();
                let factored = reused || self.factor(mu);
                if reused {
                    t.reused += 1;
                } else {
                    t.factorization += tf.elapsed();
                    t.factorizations += 1;
                }
                if !factored {
                    rep.rejected += 1;
                    mu *= nu;
                    nu *= 2.0;
                    if !mu.is_finite() || nu > 1e30 {
                        break 'outer;
                    }
                    continue;
                }
                let tsv = Instant::now();
                self.solve();
                t.solve += tsv.elapsed();

                let free = &self.patterns[0].free;
                let hnorm = self.delta.iter().map(|v| v * v).sum::<f64>().sqrt();
                let xnorm = free.iter().map(|&i| x[i] * x[i]).sum::<f64>().sqrt();
                if hnorm <= o.step_tolerance * (xnorm + o.step_tolerance) {
                    rep.converged = true;
                    break 'outer;
                }
                // Decrease of the Gauss–Newton model `E + 2gᵀδ + δᵀJᵀWJδ`;
                // with a fresh factor `(JᵀWJ + μI)δ = −g` makes it δ·(μδ − g).
                let pred: f64 = if reused {
                    let p = &self.patterns[0];
                    let curv = p.st.model_curvature(&self.rows, &self.row_w, &self.delta);
                    let gd: f64 = self.delta.iter().zip(&self.grad).map(|(h, g)| h * g).sum();
                    -2.0 * gd - curv
                } else {
                    self.delta
                        .iter()
                        .zip(&self.grad)
                        .map(|(h, g)| h * (mu * h - g))
                        .sum()
                };

                let ta = Instant::now();
                self.x_trial.clear();
                self.x_trial.extend_from_slice(x);
                for (k, &i) in free.iter().enumerate() {
                    self.x_trial[i] += self.delta[k];
                }
                let xt = std::mem::take(&mut self.x_trial);
                // The last step this call may take needs no Jacobian there.
                let last = rep.iterations + 1 >= o.max_iterations;
                let into = if last {
                    Buffer::TrialResiduals
                } else {
                    Buffer::Trial
                };
                let trial = self.evaluate(terms, &xt, into);
                self.x_trial = xt;
                t.evaluations += 1;
                t.assembly += ta.elapsed();

                let rho = if pred > 0.0 {
                    (cur.energy - trial.energy) / pred
                } else {
                    -1.0
                };
                if trial.energy.is_finite() && rho > 0.0 {
                    x.copy_from_slice(&self.x_trial);
                    if !last {
                        std::mem::swap(&mut self.rows, &mut self.trial);
                    }
                    cur = trial;
                    mu *= (1.0 / MAX_DAMPING_DECREASE).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    rep.iterations += 1;
                    rep.energy.push(cur.energy);
                    rep.terms.push(cur.terms.clone());
                    break;
                }
                if reused {
                    // The stale factor's step failed: retry with a fresh
                    // factorization at the same damping.
                    continue;
                }
                rep.rejected += 1;
                mu *= nu;
                nu *= 2.0;
                if !mu.is_finite() || nu > 1e30 {
                    // No decrease possible at any damping: stationary to
                    // working precision.
                    rep.converged = true;
                    break 'outer;
                }
            }
        }
        if rep.iterations >= o.max_iterations && cur.energy <= o.energy_threshold {
            rep.converged = true;
        }
        rep.timing = t;
        self.last_mu = Some(mu);
        Ok(rep)
    }

    fn assemble_current(&mut self) {
        let p = &mut self.patterns[0];
        p.st.assemble(&self.rows, &self.row_w, &mut self.jtj, &mut self.grad);
        p.max_diag =
            p.st.diag_slot
                .iter()
                .map(|&s| self.jtj[s])
                .fold(0.0f64, f64::max);
    }

    /// Linearize at the current rows: the gradient `JᵀWr` always, the
    /// normal matrix `JᵀWJ` unless `may_keep` (a kept factorization might
    /// still serve). Returns, when the matrix was deferred, the relative
    /// change `‖√W J − √W J_f‖_F / ‖√W J‖_F` from the factored
    /// linearization `J_f`.
    fn linearize(&mut self, may_keep: bool) -> Option<f64> {
        if !may_keep {
            self.assemble_current();
            return None;
        }
        let p = &self.patterns[0];
        let (diff, norm) =
            p.st.gradient_and_change(&self.rows, &self.row_w, &p.jac, &mut self.grad);
        Some(if norm > 0.0 {
            (diff / norm).sqrt()
        } else {
            f64::INFINITY
        })
    }

    /// The damping a step at `μ` runs at with the pattern's kept
    /// factorization, if it may: `μ` itself when the factored damping is
    /// within [`REUSE_DAMPING`] of it; the factored damping when that is one
    /// LM decrease above `μ` and not yet held there.
    fn kept_damping(&self, mu: f64) -> Option<f64> {
        let p = &self.patterns[0];
        let mu_f = p.factored?;
        if (mu - mu_f).abs() <= REUSE_DAMPING * mu {
            Some(mu)
        } else if !p.held && mu_f > mu && mu_f <= MAX_DAMPING_DECREASE * (1.0 + REUSE_DAMPING) * mu
        {
            Some(mu_f)
        } else {
            None
        }
    }

    /// Numeric Cholesky of `JᵀWJ + μI` into the pattern's storage; `false`
    /// on a non-positive pivot.
    fn factor(&mut self, mu: f64) -> bool {
        let p = &mut self.patterns[0];
        self.damped.copy_from_slice(&self.jtj);
        for &s in &p.st.diag_slot {
            self.damped[s] += mu;
        }
        let n = p.free.len();
        let a = SparseColMatRef::new(p.st.symbolic(n), &self.damped);
        let stack = MemStack::new(&mut p.mem);
        let ok = p
            .symbolic
            .factorize_numeric_llt(
                &mut p.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .is_ok();
        p.factored = ok.then_some(mu);
        p.held = false;
        if ok {
            p.st.weighted_jacobian(&self.rows, &self.row_w, &mut p.jac);
        }
        ok
    }

    /// `δ = −(JᵀWJ + μI)⁻¹ JᵀWr` with the current factor.
    fn solve(&mut self) {
        let p = &mut self.patterns[0];
        for (d, g) in self.delta.iter_mut().zip(&self.grad) {
            *d = -g;
        }
        let n = p.free.len();
        let llt =
            faer::sparse::linalg::cholesky::LltRef::<'_, u32, f64>::new(&p.symbolic, &p.l_values);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.delta, n, 1);
        let stack = MemStack::new(&mut p.mem);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    }
}

#[cfg(test)]
mod tests {
    use crate::lsq::{jacobian_fd_error, Options, Rows, Solver, Term, Weighted};

    /// r = (x0 − 1, 10(x1 − x0²)): Rosenbrock as least squares.
    struct Rosen;
    impl Term for Rosen {
        fn name(&self) -> &str {
            "rosen"
        }
        fn eval(&self, x: &[f64], out: &mut Rows) {
            out.push(x[0] - 1.0, &[(0, 1.0)]);
            out.push(10.0 * (x[1] - x[0] * x[0]), &[(0, -20.0 * x[0]), (1, 10.0)]);
        }
    }

    #[test]
    fn rosenbrock_converges() {
        let mut s = Solver::new(2, &[]);
        let mut x = vec![-1.2, 1.0];
        let r = s
            .minimize(&[Weighted::new(1.0, &Rosen)], &mut x, &Options::default())
            .unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-10 && (x[1] - 1.0).abs() < 1e-10,
            "{x:?}"
        );
        assert!(r.converged);
        assert!(*r.energy.last().unwrap() < 1e-20);
        assert_eq!(s.pattern_builds(), 1);
        // Energies decrease monotonically.
        assert!(r.energy.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn fixed_variables_keep_their_values() {
        let mut s = Solver::new(2, &[1]);
        let mut x = vec![3.0, 4.0];
        s.minimize(&[Weighted::new(1.0, &Rosen)], &mut x, &Options::default())
            .unwrap();
        assert_eq!(x[1], 4.0);
        // Minimizer of (x0−1)² + 100(4 − x0²)² is near x0 = 2.
        assert!((x[0] - 2.0).abs() < 0.01, "{x:?}");
    }

    #[test]
    fn fd_check_of_rosenbrock() {
        assert!(jacobian_fd_error(&Rosen, &[0.3, -0.7], 1e-6) < 1e-8);
    }
}
