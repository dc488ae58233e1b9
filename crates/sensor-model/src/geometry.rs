//! Array geometry: single-axis sensing elements (SPEC §1).

use nalgebra::Vector3;

/// One single-axis accelerometer: where it sits and what it senses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingElement {
    /// Position `r_i` of the proof mass in the array (body) frame, m.
    pub position_m: Vector3<f64>,
    /// Unit sensing axis `e_i` in the array frame.
    pub axis: Vector3<f64>,
}

/// Errors in an array description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// The array has no elements.
    #[error("the array has no sensing elements")]
    Empty,
    /// A position or axis component is NaN or infinite.
    #[error("element {index}: non-finite position or axis")]
    NonFinite {
        /// Zero-based element index.
        index: usize,
    },
    /// An axis is not of unit length (within 1e-9).
    #[error("element {index}: axis has norm {norm}, expected 1")]
    AxisNotUnit {
        /// Zero-based element index.
        index: usize,
        /// The norm that was given.
        norm: f64,
    },
}

/// A validated array of single-axis sensing elements (the invariant: at
/// least one element, finite values, unit axes).
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayGeometry {
    elements: Vec<SensingElement>,
}

impl ArrayGeometry {
    /// Validate and build an array from its elements.
    pub fn try_new(elements: Vec<SensingElement>) -> Result<Self, GeometryError> {
        if elements.is_empty() {
            return Err(GeometryError::Empty);
        }
        for (index, e) in elements.iter().enumerate() {
            if !(e.position_m.iter().all(|x| x.is_finite()) && e.axis.iter().all(|x| x.is_finite())) {
                return Err(GeometryError::NonFinite { index });
            }
            let norm = e.axis.norm();
            if (norm - 1.0).abs() > 1e-9 {
                return Err(GeometryError::AxisNotUnit { index, norm });
            }
        }
        Ok(ArrayGeometry { elements })
    }

    /// The sensing elements, in reading order.
    pub fn elements(&self) -> &[SensingElement] {
        &self.elements
    }

    /// Number of single-axis readings per sample.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// Always false: a valid array has at least one element.
    pub fn is_empty(&self) -> bool {
        false
    }
}
