"""duvio: learning-based visual-inertial odometry in extreme underwater conditions."""

__version__ = "0.1.0"
