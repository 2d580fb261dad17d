"""Test helpers: the shortened on-path payload scenario."""

from __future__ import annotations

from fuzzyflight.quadrotor.position.short import T_OFF, T_ON, short_payload

__all__ = ["T_OFF", "T_ON", "short_payload"]
