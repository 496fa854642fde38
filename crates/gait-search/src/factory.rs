//! Step maps built from a configuration: what continuation, sweeps, atlases and summaries use
//! to get the walker's map at each configuration they visit.
//!
//! A search over configurations (a branch along `walker.slope`, an atlas over
//! `ankle.k_a x ankle.k_b`) changes a [`WalkerConfig`] and needs the step map of each one. A
//! [`MapFactory`] makes it:
//! - [`WalkerMapOptions`] builds the general engine's foot-strike map ([`WalkerMap`]);
//! - [`CompassMapOptions`] builds the compass gait's reduced-coordinate fast path
//!   ([`CompassGait`]), for configurations with the compass gait's topology and no hip torque;
//! - any closure `Fn(&WalkerConfig) -> Result<M, BuildError>` builds whatever map `M` it
//!   returns.
//!
//! ```
//! use contact_phases::WalkerConfig;
//! use gait_search::{CompassMapOptions, MapFactory, StepMap, WalkerMapOptions};
//!
//! let cfg = WalkerConfig::preset("compass-gait")?;
//! let general = WalkerMapOptions::default().build(&cfg)?;
//! let reduced = CompassMapOptions::default().build(&cfg)?;
//! assert_eq!(general.names(), reduced.names());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use contact_phases::{PhaseError, WalkerConfig};

use crate::compass::{CompassError, CompassGait};
use crate::foot_strike_map::{WalkerMap, WalkerMapOptions};
use crate::map::StepMap;

/// Why no step map could be built from a configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The general engine refused the configuration.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// The configuration has no reduced compass-gait path.
    #[error(transparent)]
    Compass(#[from] CompassError),
}

/// Builds the step map of a configuration. `Sync`: atlases build maps from several threads.
pub trait MapFactory: Sync {
    /// The map built.
    type Map: StepMap;

    /// The step map of `config`.
    fn build(&self, config: &WalkerConfig) -> Result<Self::Map, BuildError>;
}

impl<F, M> MapFactory for F
where
    F: Fn(&WalkerConfig) -> Result<M, BuildError> + Sync,
    M: StepMap,
{
    type Map = M;

    fn build(&self, config: &WalkerConfig) -> Result<M, BuildError> {
        self(config)
    }
}

impl MapFactory for WalkerMapOptions {
    type Map = WalkerMap;

    fn build(&self, config: &WalkerConfig) -> Result<WalkerMap, BuildError> {
        Ok(WalkerMap::with_options(config.clone(), *self)?)
    }
}

/// Options of the compass gait's reduced path as a [`MapFactory`]: the configuration's
/// tolerances, or these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassMapOptions {
    /// Relative tolerance, replacing `sim.rtol` (`None`: keep it). Default `Some(1e-12)`, as
    /// [`WalkerMapOptions`].
    pub rtol: Option<f64>,
    /// Absolute tolerance, replacing `sim.atol` (`None`: keep it). Default `Some(1e-12)`.
    pub atol: Option<f64>,
}

impl Default for CompassMapOptions {
    fn default() -> Self {
        CompassMapOptions {
            rtol: Some(1e-12),
            atol: Some(1e-12),
        }
    }
}

impl MapFactory for CompassMapOptions {
    type Map = CompassGait;

    fn build(&self, config: &WalkerConfig) -> Result<CompassGait, BuildError> {
        let m = CompassGait::from_config(config)?;
        let rtol = self.rtol.unwrap_or(m.options().rtol);
        let atol = self.atol.unwrap_or(m.options().atol);
        Ok(m.with_tolerances(rtol, atol)?)
    }
}
