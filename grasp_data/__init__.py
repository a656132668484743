"""Multi-FinGAN's training data: rendered views and labelled force-closure Barrett grasps per
object (``apps/make_grasp_data.py``; the design in ``docs/architecture.md``), and the trial's
grasp sources run on rendered views (``sampling``: Table I, ``apps/sample_grasps.py``)."""

from grasp_data.config import GraspSearchConfig, RenderedViewConfig
from grasp_data.errors import DatasetExistsError, GraspDataError
from grasp_data.grasps import SOURCES, ObjectGrasps, find_object_grasps
from grasp_data.pipeline import ObjectTask, make_object, run_tasks, task_rng
from grasp_data.sampling import ViewGrasps, ViewSampler
from grasp_data.store import build_index, complete_objects, load_object_grasps

__all__ = [
    "SOURCES",
    "DatasetExistsError",
    "GraspDataError",
    "GraspSearchConfig",
    "ObjectGrasps",
    "ObjectTask",
    "RenderedViewConfig",
    "ViewGrasps",
    "ViewSampler",
    "build_index",
    "complete_objects",
    "find_object_grasps",
    "load_object_grasps",
    "make_object",
    "run_tasks",
    "task_rng",
]
