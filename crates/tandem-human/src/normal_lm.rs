//! Levenberg–Marquardt on the normal equations, for the stroke extraction's refinements.
//!
//! Why not the `levenberg-marquardt` crate the per-axis fit uses: its MINPACK-style pivoted QR
//! of the whole Jacobian (four rows a sample, six columns a stroke) was two thirds of the
//! extraction's time. Here each iteration forms `JᵀJ` and `Jᵀr` once (one matrix product) and
//! solves the small damped system `(JᵀJ + λ D) δ = −Jᵀr` by Cholesky, with Marquardt's scaling
//! `D` (the largest diagonal of `JᵀJ` seen so far, per parameter). The normal equations square
//! the condition number; the extraction's parameters are bounded or sigmoid-encoded and its
//! steps damped, and its tests and the outside reference check what comes out.

use nalgebra_lm::{DMatrix, DVector};

/// A sum of squares to minimise: residuals and their Jacobian at a point (`None`: not finite).
pub trait LeastSquares {
    fn residuals(&self, p: &DVector<f64>) -> Option<DVector<f64>>;
    fn jacobian(&self, p: &DVector<f64>) -> Option<DMatrix<f64>>;
}

/// When to stop.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// An accepted step that lowers the cost by less than this fraction, where the linear model
    /// predicted no more, ends the search.
    pub ftol: f64,
    /// At most this many residual evaluations.
    pub max_evaluations: usize,
}

/// The damping that starts the search, relative to the scaling.
const INITIAL_DAMPING: f64 = 1e-3;
/// Damping beyond this means no step lowers the cost: the point is a minimum to precision.
const MAX_DAMPING: f64 = 1e12;

/// The point the search ends at, from `start`; `start` itself if its residuals are not finite.
/// It stops when a step lowers the cost by less than `ftol` of it and the linear model predicted
/// no more (as MINPACK does: a tiny step under heavy damping says little of the minimum), when
/// no damping finds a lower cost, or at the evaluation bound.
pub fn minimize(
    problem: &impl LeastSquares,
    start: DVector<f64>,
    settings: Settings,
) -> DVector<f64> {
    let mut p = start;
    let Some(mut r) = problem.residuals(&p) else {
        return p;
    };
    let mut cost = r.norm_squared();
    let mut evaluations = 1;
    let mut damping = INITIAL_DAMPING;
    let mut scale = DVector::<f64>::zeros(p.len());
    while cost > 0.0 && evaluations < settings.max_evaluations {
        let Some(j) = problem.jacobian(&p) else {
            return p;
        };
        let jtj = j.tr_mul(&j);
        let gradient = j.tr_mul(&r);
        for i in 0..p.len() {
            scale[i] = scale[i].max(jtj[(i, i)]).max(f64::MIN_POSITIVE);
        }
        // Raise the damping until a step lowers the cost (or give up).
        let accepted = loop {
            if damping > MAX_DAMPING || evaluations >= settings.max_evaluations {
                break None;
            }
            let mut a = jtj.clone();
            for i in 0..p.len() {
                a[(i, i)] += damping * scale[i];
            }
            let step = a.cholesky().map(|c| c.solve(&(-&gradient)));
            let tried = step.and_then(|step| {
                evaluations += 1;
                let t = &p + &step;
                problem
                    .residuals(&t)
                    .map(|rt| (rt.norm_squared(), rt, t, step))
            });
            match tried {
                Some((c, rt, t, step)) if c < cost => break Some((c, rt, t, step)),
                _ => damping *= 10.0,
            }
        };
        let Some((new_cost, new_r, new_p, step)) = accepted else {
            return p;
        };
        // |r + J δ|² = cost + 2 δᵀJᵀr + δᵀJᵀJδ: what the linear model expected the step to gain.
        let predicted = -(2.0 * step.dot(&gradient) + step.dot(&(&jtj * &step))) / cost;
        let gain = (cost - new_cost) / cost;
        (p, r, cost) = (new_p, new_r, new_cost);
        damping = (damping / 10.0).max(1e-15);
        if gain <= settings.ftol && predicted <= settings.ftol {
            break;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's valley as residuals `(10 (y − x²), 1 − x)`: the minimum at (1, 1).
    struct Rosenbrock;

    impl LeastSquares for Rosenbrock {
        fn residuals(&self, p: &DVector<f64>) -> Option<DVector<f64>> {
            Some(DVector::from_vec(vec![
                10.0 * (p[1] - p[0] * p[0]),
                1.0 - p[0],
            ]))
        }
        fn jacobian(&self, p: &DVector<f64>) -> Option<DMatrix<f64>> {
            Some(DMatrix::from_row_slice(
                2,
                2,
                &[-20.0 * p[0], 10.0, -1.0, 0.0],
            ))
        }
    }

    #[test]
    fn it_finds_the_bottom_of_a_curved_valley() {
        let settings = Settings {
            ftol: 1e-12,
            max_evaluations: 200,
        };
        let p = minimize(&Rosenbrock, DVector::from_vec(vec![-1.2, 1.0]), settings);
        assert!(
            (p[0] - 1.0).abs() < 1e-6 && (p[1] - 1.0).abs() < 1e-6,
            "{p}"
        );
    }

    /// A start whose residuals are not finite is returned as it is.
    #[test]
    fn a_start_it_cannot_evaluate_is_kept() {
        struct Nowhere;
        impl LeastSquares for Nowhere {
            fn residuals(&self, _: &DVector<f64>) -> Option<DVector<f64>> {
                None
            }
            fn jacobian(&self, _: &DVector<f64>) -> Option<DMatrix<f64>> {
                None
            }
        }
        let start = DVector::from_vec(vec![3.0]);
        let settings = Settings {
            ftol: 1e-6,
            max_evaluations: 10,
        };
        assert_eq!(minimize(&Nowhere, start.clone(), settings), start);
    }
}
