"""Typed errors of the training-data pipeline."""

from __future__ import annotations


class GraspDataError(Exception):
    """Bad settings or inputs of the data pipeline; the message says what to change."""


class DatasetExistsError(GraspDataError):
    """The output folder already holds a dataset and neither resume nor a new folder was asked."""
