"""The errors of ``fabc firmware`` (:mod:`toolkit.embedded.firmware`), shared by its modules.

Every one is a :class:`~toolkit.core.errors.ToolkitError` and a :class:`RuntimeError`; the CLI turns them into one-line
messages with their ``exit_code``.
"""

from __future__ import annotations

from toolkit.core.errors import ToolkitError

__all__ = ["FirmwareError", "FirmwareStepError", "FirmwareTimeoutError", "FirmwareToolMissingError"]


class FirmwareError(ToolkitError, RuntimeError):
    """The firmware could not be built or run: a tool is missing or failed, or the firmware broke the protocol or
    stopped (``exit_code`` 3)."""

    exit_code = 3


class FirmwareToolMissingError(FirmwareError):
    """The emulator or the cross tools are not installed; the message names the Debian package."""


class FirmwareTimeoutError(FirmwareError):
    """The firmware did not answer within its time limit (it hangs); it was stopped."""


class FirmwareStepError(FirmwareError):
    """``<design>_follower_step`` refused a sample (a non-finite input or output, or its parameters): the
    computation failed (``exit_code`` 4)."""

    exit_code = 4
