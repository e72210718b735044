"""The serial side of the arm's bus: dynamixel-sdk's port, its failures and the hardware errors.

Every error here is a one-line ReuseError. A port that fails under the driver (adapter
unplugged, bus or emulator gone) raises `PortFailure` instead of pyserial's or termios'
exceptions, so the driver can switch the torque off where the bus still answers and say so.
"""

from __future__ import annotations

import os
import select
import termios

import serial
from dynamixel_sdk import PortHandler

from . import control_table as ct
from ..errors import ReuseError

_PORT_ERRORS = (OSError, termios.error, serial.SerialException)  # SerialException: older pyserial


def usb_latency_timer_ms(port_name: str) -> int | None:
    """The FTDI latency timer of a /dev/ttyUSB* adapter (USB2Dynamixel, U2D2), if it has one."""
    name = os.path.basename(os.path.realpath(port_name))
    try:
        with open(f"/sys/bus/usb-serial/devices/{name}/latency_timer") as fh:
            return int(fh.read().strip())
    except (OSError, ValueError):
        return None


class HardwareError(ReuseError):
    """The arm or its bus failed. Raised by the driver after the torque is switched off, with
    the servos that could not be confirmed off named in the message."""


class BusError(HardwareError):
    pass


class PortFailure(BusError):
    """The serial port itself failed: the adapter was unplugged, or the bus or emulator is gone."""


class ServoError(HardwareError):
    """A status packet carried error bits: names the servo, its joint and each bit."""

    def __init__(self, servo_id: int, joint: int, error: int, context: str = ""):
        self.servo_id, self.joint, self.error = servo_id, joint, error
        self.bits = ct.error_names(error)
        where = f" {context}" if context else ""
        super().__init__(f"servo {servo_id} (joint {joint}) reported {' + '.join(self.bits)} error "
                         f"(status error byte 0x{error:02x}){where}")


class BusPort(PortHandler):
    """dynamixel-sdk's PortHandler, waiting in select() instead of spinning on a zero-timeout
    read (keeps a CPU free on small machines), with an optional lower bound on the packet
    timeout (tests widen it so a loaded machine cannot fake a dropped reply)."""

    def __init__(self, port_name: str, min_timeout_ms: float | None = None):
        super().__init__(port_name)
        self.min_timeout_ms = min_timeout_ms

    def setPacketTimeout(self, packet_length):
        super().setPacketTimeout(packet_length)
        if self.min_timeout_ms is not None:
            self.packet_timeout = max(self.packet_timeout, self.min_timeout_ms)

    def readPort(self, length):
        try:
            data = self.ser.read(length)
            if not data:
                left_ms = self.packet_timeout - self.getTimeSinceStart()
                if left_ms > 0:
                    select.select([self.ser.fileno()], [], [], min(left_ms, 5.0) / 1000.0)
                    data = self.ser.read(length)
            return data
        except _PORT_ERRORS as exc:
            raise self.failure(exc) from None

    def writePort(self, packet):
        try:
            return self.ser.write(packet)
        except _PORT_ERRORS as exc:
            raise self.failure(exc) from None

    def clearPort(self):
        try:
            self.ser.reset_input_buffer()
        except _PORT_ERRORS as exc:
            raise self.failure(exc) from None

    def closePort(self):
        try:
            super().closePort()
        except _PORT_ERRORS:  # a vanished device: nothing left to close
            self.is_open = False

    def failure(self, exc: BaseException) -> PortFailure:
        detail = exc.args[-1] if isinstance(exc, termios.error) and exc.args else exc
        return PortFailure(f"serial port {self.port_name} failed ({detail}): the adapter was unplugged or "
                           f"the bus (or its emulator) is gone")
