//! What every serial measurement model holds besides its measurements — the chain, the parameter table, the residual
//! blocks and the σ of each row — and the accessors they share.

use super::chain::Chain;
use crate::error::{shape, Result};
use crate::model::{check_sigmas, BlockKind};
use kinecal_kinematics::Parameter;

/// The shared part of a serial measurement model.
#[derive(Clone, Debug)]
pub(crate) struct Base {
    pub chain: Chain,
    pub params: Vec<Parameter>,
    pub blocks: Vec<BlockKind>,
    pub sigmas: Option<Vec<f64>>,
}

impl Base {
    /// `n_blocks` blocks of kind `block` on `chain`; the robot's parameters, then `extra`.
    pub fn new(
        chain: Chain,
        block: BlockKind,
        n_blocks: usize,
        extra: Vec<Parameter>,
    ) -> Result<Base> {
        let mut params = chain.params();
        params.extend(extra);
        Ok(Base {
            chain,
            params,
            blocks: crate::alloc::filled("residual blocks", block, n_blocks)?,
            sigmas: None,
        })
    }

    /// Number of residual rows.
    pub fn rows(&self) -> usize {
        self.blocks.iter().map(|b| b.rows()).sum()
    }

    /// One σ for every row.
    pub fn set_sigma(&mut self, sigma: f64) -> Result<()> {
        let v = crate::alloc::filled("standard deviations", sigma, self.rows())?;
        check_sigmas(&v)?;
        self.sigmas = Some(v);
        Ok(())
    }

    /// One σ per row.
    pub fn set_row_sigmas(&mut self, sigmas: Vec<f64>) -> Result<()> {
        let m = self.rows();
        if sigmas.len() != m {
            return Err(shape(
                "sigmas",
                format!("length {m} (one per residual row)"),
                sigmas.len().to_string(),
            ));
        }
        check_sigmas(&sigmas)?;
        self.sigmas = Some(sigmas);
        Ok(())
    }
}

/// The inherent methods every serial measurement model shares (`with_sigma`, `with_row_sigmas`,
/// `with_directions`, `robot`, `robot_at`); the type has a field `base: Base`.
macro_rules! serial_model_methods {
    ($t:ty) => {
        impl $t {
            /// The same model with one standard deviation for every residual row (the rows' unit: m for
            /// positions).
            ///
            /// # Errors
            /// [`crate::IdentifyError::InvalidData`] for a non-positive or non-finite σ.
            pub fn with_sigma(mut self, sigma: f64) -> Result<Self> {
                self.base.set_sigma(sigma)?;
                Ok(self)
            }

            /// The same model with one standard deviation per residual row (in the row's unit).
            ///
            /// # Errors
            /// A shape error for the wrong length, [`crate::IdentifyError::InvalidData`] naming the first
            /// non-positive or non-finite σ.
            pub fn with_row_sigmas(mut self, sigmas: Vec<f64>) -> Result<Self> {
                self.base.set_row_sigmas(sigmas)?;
                Ok(self)
            }

            /// The same model with the approach direction of every joint at every configuration of the chain
            /// (`n × J`, −1/0/+1; see `kinecal_kinematics::eval::approach_directions`): needed when the robot's
            /// backlash `jN.b` is non-zero or identified.
            ///
            /// # Errors
            /// Shape and value errors naming `directions`.
            pub fn with_directions(mut self, directions: &[f64]) -> Result<Self> {
                self.base.chain.set_directions(directions)?;
                Ok(self)
            }

            /// The robot the model was built from.
            pub fn robot(&self) -> &kinecal_kinematics::Robot {
                &self.base.chain.robot
            }

            /// The robot with the values of `x` (a model parameter vector, e.g. an identification result's `x`;
            /// the model's own parameters after the robot's are ignored).
            ///
            /// # Errors
            /// A shape error if `x` is shorter than the robot's parameters; kinematics errors for non-finite values.
            pub fn robot_at(&self, x: &[f64]) -> Result<kinecal_kinematics::Robot> {
                self.base.chain.robot_at(x)
            }
        }
    };
}

/// The [`crate::Model`] methods every serial measurement model shares, inside its `impl Model` block.
macro_rules! model_accessors {
    () => {
        fn parameters(&self) -> &[kinecal_kinematics::Parameter] {
            &self.base.params
        }
        fn n_residuals(&self) -> usize {
            self.base.rows()
        }
        fn blocks(&self) -> &[crate::model::BlockKind] {
            &self.base.blocks
        }
        fn sigmas(&self) -> Option<&[f64]> {
            self.base.sigmas.as_deref()
        }
    };
}

pub(crate) use {model_accessors, serial_model_methods};
