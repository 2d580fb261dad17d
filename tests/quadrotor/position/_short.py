"""Test helpers: the shortened on-path payload scenario and a rolled inner scan."""

from __future__ import annotations

import dataclasses

from fuzzyflight.quadrotor.position.short import T_OFF, T_ON, short_payload

__all__ = ["T_OFF", "T_ON", "rolled", "short_payload"]


def rolled(setup):
    """The setup with a rolled inner scan (short compile times; identical results)."""
    return dataclasses.replace(setup, timing=dataclasses.replace(setup.timing, unroll=1))
