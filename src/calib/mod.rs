//! The one-site calibration: scene buffering, the POS solution of the stop, the adjustment and
//! the calibration file.

pub mod file;
pub mod scene;
pub mod stop;

pub use scene::{Pushed, RawSceneRecorder, Scene, SceneBuffer, SceneBufferConfig, SceneStats};
pub use stop::{
    solve_stop, NavRecord, PerformanceRecord, PosAccuracy, PosRecords, StopError, StopLimits,
    StopSolution, TimeSyncRecord,
};
