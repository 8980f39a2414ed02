//! Modal-integral tables, computed once per parameter set from the basis sampled at the
//! quadrature nodes: products ∫ x^p φ_i^(a) φ_j^(b) dx, weighted products with any
//! sampled weight (e.g. an outboard integral), moments, boundary values, and nested
//! outboard tables ∫ φ_i^(a) φ_j^(b) (∫_x^L φ_k^(c) dξ) dx.
//!
//! Every table is a small dense product Φ_aᵀ diag(w · weight) Φ_b over the stored
//! samples, so a full set for 20 modes costs well under a millisecond after sampling.

use super::basis::{AdmissibleFunctions, MAX_DERIV};
use super::error::ModesError;
use super::quadrature::Quadrature;
use nalgebra::{DMatrix, DVector};

/// The basis sampled on a quadrature of its domain [0, L], with tip and root values.
#[derive(Debug, Clone)]
pub struct ModalTables {
    length: f64,
    quad: Quadrature,
    /// samples[d](m, i) = φ_i^(d)(x_m).
    samples: Vec<DMatrix<f64>>,
    tip: Vec<DVector<f64>>,
    root: Vec<DVector<f64>>,
}

impl ModalTables {
    /// Samples `basis` on `quad`, which must span exactly [0, L].
    pub fn new(basis: &dyn AdmissibleFunctions, quad: Quadrature) -> Result<Self, ModesError> {
        let (a, b) = quad.interval();
        let l = basis.length();
        if a != 0.0 || (b - l).abs() > 1e-14 * l {
            return Err(ModesError::DomainMismatch { a, b, length: l });
        }
        let samples = basis.eval_all_derivs(quad.nodes())?;
        let ends = basis.eval_all_derivs(&[0.0, l])?;
        let root = ends.iter().map(|m| m.row(0).transpose()).collect();
        let tip = ends.iter().map(|m| m.row(1).transpose()).collect();
        Ok(Self {
            length: l,
            quad,
            samples,
            tip,
            root,
        })
    }

    /// With the quadrature [`Quadrature::for_basis`] picks for x^`max_power` weights.
    pub fn for_basis(
        basis: &dyn AdmissibleFunctions,
        max_power: usize,
    ) -> Result<Self, ModesError> {
        Self::new(basis, Quadrature::for_basis(basis, max_power)?)
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    pub fn quadrature(&self) -> &Quadrature {
        &self.quad
    }

    /// Φ(m, i) = φ_i^(deriv)(x_m) at the quadrature nodes.
    pub fn samples(&self, deriv: usize) -> Result<&DMatrix<f64>, ModesError> {
        self.samples.get(deriv).ok_or(ModesError::DerivOrder {
            deriv,
            max: MAX_DERIV,
        })
    }

    /// φ_i^(deriv)(L): payload terms.
    pub fn tip_values(&self, deriv: usize) -> Result<&DVector<f64>, ModesError> {
        self.tip.get(deriv).ok_or(ModesError::DerivOrder {
            deriv,
            max: MAX_DERIV,
        })
    }

    /// φ_i^(deriv)(0): reactions at the hub.
    pub fn root_values(&self, deriv: usize) -> Result<&DVector<f64>, ModesError> {
        self.root.get(deriv).ok_or(ModesError::DerivOrder {
            deriv,
            max: MAX_DERIV,
        })
    }

    /// T(i, j) = ∫_0^L x^p φ_i^(a) φ_j^(b) dx.
    pub fn product(&self, a: usize, b: usize, p: u32) -> Result<DMatrix<f64>, ModesError> {
        let weight = self.powers(p);
        self.weighted_product(a, b, &weight)
    }

    /// T(i, j) = ∫_0^L ω(x) φ_i^(a) φ_j^(b) dx with ω given at the nodes, e.g.
    /// ω = `quadrature().outboard(|xi| xi)` for ∫ φ_i'φ_j' (∫_x^L ξ dξ) dx.
    pub fn weighted_product(
        &self,
        a: usize,
        b: usize,
        weight: &[f64],
    ) -> Result<DMatrix<f64>, ModesError> {
        let pa = self.samples(a)?;
        let pb = self.samples(b)?;
        let scale = self.scaled_weights(weight)?;
        // Φ_aᵀ diag(scale) Φ_b, formed by scaling the rows of Φ_b once.
        let mut scaled = pb.clone();
        for (m, mut row) in scaled.row_iter_mut().enumerate() {
            row *= scale[m];
        }
        Ok(pa.transpose() * scaled)
    }

    /// v_i = ∫_0^L x^p φ_i^(a) dx.
    pub fn moment(&self, a: usize, p: u32) -> Result<DVector<f64>, ModesError> {
        let weight = self.powers(p);
        self.weighted_moment(a, &weight)
    }

    /// v_i = ∫_0^L ω(x) φ_i^(a) dx with ω at the nodes.
    pub fn weighted_moment(&self, a: usize, weight: &[f64]) -> Result<DVector<f64>, ModesError> {
        let pa = self.samples(a)?;
        let scale = DVector::from_vec(self.scaled_weights(weight)?);
        Ok(pa.transpose() * scale)
    }

    /// H(m, k) = ∫_{x_m}^L φ_k^(c)(ξ) dξ at every node (exact for the node interpolant,
    /// which the quadrature from [`Quadrature::for_basis`] resolves to round-off).
    pub fn outboard_modes(&self, c: usize) -> Result<DMatrix<f64>, ModesError> {
        self.quad.outboard_sampled_columns(self.samples(c)?)
    }

    /// `T[k](i, j)` = ∫_0^L φ_i^(a) φ_j^(b) (∫_x^L φ_k^(c) dξ) dx, the nested tables from
    /// the axial force of the outboard beam.
    pub fn nested_product(
        &self,
        a: usize,
        b: usize,
        c: usize,
    ) -> Result<Vec<DMatrix<f64>>, ModesError> {
        let h = self.outboard_modes(c)?;
        (0..h.ncols())
            .map(|k| {
                let weight: Vec<f64> = h.column(k).iter().copied().collect();
                self.weighted_product(a, b, &weight)
            })
            .collect()
    }

    fn powers(&self, p: u32) -> Vec<f64> {
        self.quad.nodes().iter().map(|x| x.powi(p as i32)).collect()
    }

    fn scaled_weights(&self, weight: &[f64]) -> Result<Vec<f64>, ModesError> {
        let w = self.quad.weights();
        if weight.len() != w.len() {
            return Err(ModesError::LengthMismatch {
                what: "table weight at the nodes",
                expected: w.len(),
                got: weight.len(),
            });
        }
        if let Some(m) = weight.iter().position(|v| !v.is_finite()) {
            return Err(ModesError::NonFiniteValue {
                what: "table weight".to_string(),
                x: self.quad.nodes()[m],
                value: weight[m],
            });
        }
        Ok(w.iter().zip(weight).map(|(w, v)| w * v).collect())
    }
}

/// ∫_0^L x^p φ_i^(a) φ_j^(b) dx with the quadrature chosen for the basis. Build a
/// [`ModalTables`] instead when several tables share one basis.
pub fn product_table(
    basis: &dyn AdmissibleFunctions,
    a: usize,
    b: usize,
    p: u32,
) -> Result<DMatrix<f64>, ModesError> {
    ModalTables::for_basis(basis, p as usize)?.product(a, b, p)
}
