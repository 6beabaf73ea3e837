"""odofuse: car odometry by fusing stereo vision, IMU and GPS.

Layout (evo-style core/tools split):

- ``odofuse.core``     pure maths: geometry, GNSS, IMU mechanisation, metrics (numpy only)
- ``odofuse.fusion``   estimators: particle filter core, thesis cascades, joint filter, EKF/UKF
- ``odofuse.vision``   the only importer of OpenCV: stereo depth and visual odometry
- ``odofuse.io``       every file format (KITTI odometry/raw, trajectories, artefacts)
- ``odofuse.data``     typed data model (``Sequence``) and dataset loaders, synthetic drive
- ``odofuse.pipeline`` declared step DAG, content-addressed cache, Hydra glue
- ``odofuse.report``   tables, plots, Markdown/HTML reports
"""

__version__ = "0.1.0"
