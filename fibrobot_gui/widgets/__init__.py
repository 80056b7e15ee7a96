"""Widgets of the operator application, each taking the core objects it shows."""
