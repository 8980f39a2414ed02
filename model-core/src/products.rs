//! The signals a model's damping of products of fields needs ([`Model::frac_products`]):
//! s_k(q) = Π q[i] over product k's indices. The runtime keeps D^alpha s_k with the same
//! operator as the coordinates'; these are the values, rates and derivatives it composes
//! into `frac` and the Jacobians.

use crate::model::Model;

/// A model's products of coordinates, each as its state indices (repeated for powers).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FracProducts {
    pub products: Vec<Vec<usize>>,
}

impl FracProducts {
    pub fn of<M: Model + ?Sized>(model: &M) -> Self {
        FracProducts {
            products: model.frac_products(),
        }
    }

    pub fn len(&self) -> usize {
        self.products.len()
    }

    pub fn is_empty(&self) -> bool {
        self.products.is_empty()
    }

    /// s_k(q) into `out[k]`.
    pub fn values(&self, q: &[f64], out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.products) {
            *o = p.iter().map(|&i| q[i]).product();
        }
    }

    /// ds_k/dt = Σ_j ∂s_k/∂q_j u_j into `out[k]` (D^1 of the products: Kelvin–Voigt).
    pub fn rates(&self, q: &[f64], u: &[f64], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = 0.0;
            self.gradient(k, q, |j, g| *o += g * u[j]);
        }
    }

    /// Calls `f(j, ∂s_k/∂q_j)` once per factor of product k (an index repeated for a
    /// power is called once per factor; the calls add up to the derivative).
    pub fn gradient(&self, k: usize, q: &[f64], mut f: impl FnMut(usize, f64)) {
        let p = &self.products[k];
        for (a, &j) in p.iter().enumerate() {
            let g: f64 = p
                .iter()
                .enumerate()
                .filter(|(b, _)| *b != a)
                .map(|(_, &i)| q[i])
                .product();
            f(j, g);
        }
    }

    /// Calls `f(j, ∂(ds_k/dt)/∂q_j)` = Σ_l ∂²s_k/∂q_j∂q_l u_l, once per ordered pair of
    /// distinct factors (the calls add up to the derivative).
    pub fn rate_gradient(&self, k: usize, q: &[f64], u: &[f64], mut f: impl FnMut(usize, f64)) {
        let p = &self.products[k];
        for (a, &j) in p.iter().enumerate() {
            for (b, &l) in p.iter().enumerate() {
                if a == b {
                    continue;
                }
                let g: f64 = p
                    .iter()
                    .enumerate()
                    .filter(|(c, _)| *c != a && *c != b)
                    .map(|(_, &i)| q[i])
                    .product();
                f(j, g * u[l]);
            }
        }
    }

    /// df/dq += w Σ_k df/dfrac_(dim+k) ∂s_k/∂q: the product columns of `dfdfrac`
    /// (row-major `dim x (dim + len)`) through an operator whose D^alpha s_k moves by w
    /// per unit of s_k (the fractional operator's diagonal weight).
    pub fn compose_fractional(&self, dfdfrac: &[f64], q: &[f64], w: f64, dfdq: &mut [f64]) {
        let n = q.len();
        let stride = n + self.len();
        for i in 0..n {
            for k in 0..self.len() {
                let c = w * dfdfrac[i * stride + n + k];
                if c != 0.0 {
                    self.gradient(k, q, |j, g| dfdq[i * n + j] += c * g);
                }
            }
        }
    }

    /// The same for α = 1, where D^1 s_k = ds_k/dt depends on q and u: df/du gains
    /// df/dfrac_(dim+k) ∂s_k/∂q, df/dq gains df/dfrac_(dim+k) ∂(ds_k/dt)/∂q.
    pub fn compose_kelvin_voigt(
        &self,
        dfdfrac: &[f64],
        q: &[f64],
        u: &[f64],
        dfdq: &mut [f64],
        dfdu: &mut [f64],
    ) {
        let n = q.len();
        let stride = n + self.len();
        for i in 0..n {
            for k in 0..self.len() {
                let c = dfdfrac[i * stride + n + k];
                if c != 0.0 {
                    self.gradient(k, q, |j, g| dfdu[i * n + j] += c * g);
                    self.rate_gradient(k, q, u, |j, g| dfdq[i * n + j] += c * g);
                }
            }
        }
    }

    /// The `frac` of α = 1 (Kelvin–Voigt) at (q, u): the rates of the coordinates, then of
    /// the products.
    pub fn kelvin_voigt(&self, q: &[f64], u: &[f64]) -> Vec<f64> {
        let mut frac = u.to_vec();
        frac.resize(u.len() + self.len(), 0.0);
        self.rates(q, u, &mut frac[u.len()..]);
        frac
    }
}

/// Length of a model's `frac`: its dimension plus its products.
pub fn frac_len<M: Model + ?Sized>(model: &M) -> usize {
    model.dim() + model.frac_products().len()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// s = q0² q1: values, rates and derivatives against the hand-derived ones.
    #[test]
    fn a_cubic_product_by_hand() {
        let p = FracProducts {
            products: vec![vec![0, 0, 1]],
        };
        let (q, u) = ([2.0, 3.0], [0.5, -1.0]);
        let mut s = [0.0];
        p.values(&q, &mut s);
        assert_eq!(s[0], 12.0);
        p.rates(&q, &u, &mut s);
        // 2 q0 q1 u0 + q0² u1 = 6 - 4.
        assert_eq!(s[0], 2.0);
        let mut g = [0.0; 2];
        p.gradient(0, &q, |j, v| g[j] += v);
        assert_eq!(g, [12.0, 4.0]);
        // d/dq0 (2 q0 q1 u0 + q0² u1) = 2 q1 u0 + 2 q0 u1; d/dq1 = 2 q0 u0.
        let mut h = [0.0; 2];
        p.rate_gradient(0, &q, &u, |j, v| h[j] += v);
        assert_eq!(h, [3.0 - 4.0, 2.0]);
        assert_eq!(p.kelvin_voigt(&q, &u), vec![0.5, -1.0, 2.0]);
    }
}
