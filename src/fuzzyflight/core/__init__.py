"""The core: what a closed-loop simulation *means*, and nothing about any vehicle or the command line.

Contracts (:mod:`.plant`, :mod:`.controller`, :mod:`.params`, :mod:`.reference`, :mod:`.signals`),
the description of a run (:mod:`.run_setup`), the closed-loop definition (:mod:`.closed_loop`), the
simulation front-ends (:mod:`.sim`), results (:mod:`.trajectory`, :mod:`.metrics`) and the plugin
registry (:mod:`.registry`). How the closed loop is made fast lives in :mod:`fuzzyflight.runtime`.
"""
