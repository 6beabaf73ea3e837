"""The thesis's own figures (Wasae 2023, Tables 4-7; docs/method.md sections 5 and 7).

The thesis states no units; odofuse reads them as metres and radians (method.md section 2).
``None`` marks a cell the thesis leaves empty ("-").
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["MODEL_LABELS", "SENSOR_LABELS", "THESIS_FIGURES"]

# Table 6/7 rows, in the thesis's order: model key -> row label.
MODEL_LABELS: MappingProxyType[str, str] = MappingProxyType(
    {
        "imu": "IMU",
        "vision": "Vision",
        "vision_imu": "IMU & Vision",
        "gps": "GPS",
        "vision_imu_gps": "IMU, Vision & GPS",
    }
)

# Table 4/5 rows: sensor key -> row label.
SENSOR_LABELS: MappingProxyType[str, str] = MappingProxyType(
    {
        "vision": "Vision",
        "imu": "IMU",
        "gps": "GPS",
    }
)

THESIS_FIGURES: MappingProxyType[str, MappingProxyType] = MappingProxyType(
    {
        # Table 4: standard deviation of error, position (read as m)
        "table4_position_std_m": MappingProxyType(
            {"vision": 0.03867, "imu": 0.5018, "gps": 0.0404}
        ),
        # Table 5: standard deviation of error, orientation (read as rad)
        "table5_orientation_std_rad": MappingProxyType(
            {"vision": 0.0427, "imu": 0.012435, "gps": None}
        ),
        # Table 6: RMS error of the position estimate (read as m)
        "table6_position_rms_m": MappingProxyType(
            {
                "imu": 34.084,
                "vision": 5.5174,
                "vision_imu": 0.1103,
                "gps": 0.0703,
                "vision_imu_gps": 0.0606,
            }
        ),
        # Table 7: RMS error of the orientation estimate (read as rad)
        "table7_orientation_rms_rad": MappingProxyType(
            {
                "imu": 0.0220,
                "vision": 0.0169,
                "vision_imu": 0.0065,
                "gps": None,
                "vision_imu_gps": None,
            }
        ),
    }
)
