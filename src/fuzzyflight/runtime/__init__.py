"""The runtime: how the core's closed loop is made fast on XLA, and nothing about its meaning.

Every layer here is tested against the plain definition in :mod:`fuzzyflight.core.closed_loop`
(see ``docs/runtime.md``): device placement and sharding (:mod:`.devices`), the executable store
(:mod:`.executables`), vectorisable elementary functions (:mod:`.fastmath`), the counter-based
measurement noise (:mod:`.noise`) and Threefry key operations (:mod:`.threefry`).
"""
