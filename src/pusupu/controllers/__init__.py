"""Discrete-time controllers: PI, position servo, force loop, Smith predictor."""

from .base import Controller

__all__ = ["Controller"]
