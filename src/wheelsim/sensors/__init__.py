"""Sensors as loop blocks: what the controllers and estimators get to see.

Hall encoders, pose and target sensors, current sensing, LIDAR, IMU, SSL vision, ideal and
noisy measurements. The compiled kernels stay in their modules.
"""

from .._namespace import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(globals(), {
    "encoder": ("HallEncoder",),
    "pose": ("NoisyPoseSensor", "TargetSensor"),
    "current": ("CurrentSensor", "CurrentSensorParams"),
    "lidar": ("LidarScanner", "Room", "CircleTarget", "PlateTarget"),
    "imu": ("SSL4Imu",),
    "vision": ("Camera", "VisionSimulator"),
    "ideal": ("IdealSpeedSensor",),
    "noise": ("AdditiveNoise",),
    "bounded_noise": ("BoundedNoiseSensor",),
})
