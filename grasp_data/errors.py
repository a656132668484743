"""Typed errors of the training-data pipeline."""

from __future__ import annotations

from cell.errors import ProjectError


class GraspDataError(ProjectError):
    """Bad settings or inputs of the data pipeline; the message says what to change."""


class DatasetExistsError(GraspDataError):
    """The output folder already holds a dataset and neither resume nor a new folder was asked."""
