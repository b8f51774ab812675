"""The controller on a target: the C of a design's step and its follower loop (:mod:`~toolkit.embedded.design_c`)
and the Cortex-M4 firmware run under QEMU (:mod:`~toolkit.embedded.firmware`), checked against the Python engine.
"""
