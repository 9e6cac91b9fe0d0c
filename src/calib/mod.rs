//! The one-site calibration: scene buffering, the POS solution of the stop, the adjustment and
//! the calibration file.
