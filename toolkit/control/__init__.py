"""The control layer: a controller as data (:mod:`~toolkit.control.model`, the public face
:mod:`~toolkit.control.design`, old path ``toolkit.design``), design files run in a child process that only states
the design (:mod:`~toolkit.control.designfile`), and the step program built from a design over the plant's signals
(:mod:`~toolkit.control.step`).  It knows no scenario and no engine.
"""
