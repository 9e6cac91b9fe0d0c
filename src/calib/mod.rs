//! The one-site calibration: scene buffering, the POS solution of the stop, the adjustment and
//! the calibration file.

pub mod exports;
pub mod file;
pub mod fine;
pub mod joint;
pub mod pipeline;
pub mod pos_input;
pub mod provenance;
mod report;
pub mod scene;
pub mod scene_rxp;
pub mod session_replay;
pub mod site;
pub mod stop;

pub use pipeline::{
    calibrate_stop, CalibrateError, Calibration, CalibrationConfig, Calibrator, PreparedStop,
    TargetReport,
};
pub use report::SOFTWARE;
pub use scene::{Pushed, RawSceneRecorder, Scene, SceneBuffer, SceneBufferConfig, SceneStats};
pub use site::{read_survey_csv, read_survey_csv_in, SiteFile, SurveyedTarget};
pub use stop::{
    solve_stop, NavRecord, PerformanceRecord, PosAccuracy, PosRecords, StopError, StopLimits,
    StopSolution, TimeSyncRecord,
};
