"""Where the shipped LAHC-tuned gains of seed 000 are (``tuned_gains.toml``, written by
``fuzzyflight tune --table3`` as ``OUT/tuned_gains.toml``; the command and cost are in the file's
header). The plugin registers it for the plant, so ``fuzzyflight run quadrotor-payload-onpath --tuned``
uses it; ``python -m fuzzyflight.quadrotor.position.tuned`` prints the path.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def tuned_gains_path() -> Path:
    """Path of the shipped tuned-gains file (a ``[controller.NAME]`` TOML, as ``--gains`` reads)."""
    return Path(str(resources.files(__package__) / "tuned_gains.toml"))


if __name__ == "__main__":
    print(tuned_gains_path())
