"""State estimators a controller can own in its state."""

from trackctl.estimators.kalman import KalmanFilter, KalmanState, ar1_augmented

__all__ = ["KalmanFilter", "KalmanState", "ar1_augmented"]
