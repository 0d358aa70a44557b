"""Encode and decode the rig's frames through the DBC, with E2E protection on the control path.

As cantools does, everything is compiled once at load: the message objects, their
signal ranges and which messages carry an E2E header. Encoding and decoding then do
little more than call cantools.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import cantools
from cantools.database.can import Database, Message

from hilrig.errors import ProtocolError
from hilrig.protocol.binding import HILRIG_DBC, Binding, BoundEstop, Protection
from hilrig.protocol.e2e import COUNTER_MODULO, CounterCheck, CounterResult, E2EStatus, crc_ok, protect
from hilrig.protocol.vocabulary import EmergencyStopSource

DBC_PATH = HILRIG_DBC


def _ranges(m: Message) -> dict[str, tuple[float, float]]:
    """Each bounded signal's range; a side the DBC leaves open is unbounded."""
    return {
        s.name: (
            -math.inf if s.minimum is None else float(s.minimum),
            math.inf if s.maximum is None else float(s.maximum),
        )
        for s in m.signals
        if s.minimum is not None or s.maximum is not None
    }


@dataclass(frozen=True, slots=True)
class Frame:
    """A decoded frame."""

    name: str
    signals: Mapping[str, Any]
    status: E2EStatus
    lost: int = 0
    timestamp: float = 0.0
    frame_id: int = 0

    def __getitem__(self, key: str) -> Any:
        return self.signals[key]


@dataclass
class _Spec:
    message: Message
    protected: bool  # E2E Profile 1: its CRC is in byte 0
    counter_modulo: int | None
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    counter: str = "Counter"  # its counter signal, when counter_modulo is set
    crc: str = "CRC"
    data_id: int = -1  # Profile 1's data ID: hilrig's own messages use their frame ID
    stop: BoundEstop | None = None  # the rig's own E-stop message: a frame of it at stop is an EmergencyStop

    #: Every signal the message carries: what an encode must give, counter and CRC filled in.
    names: frozenset[str] = field(init=False)

    def __post_init__(self) -> None:
        if self.data_id < 0:
            self.data_id = self.message.frame_id
        self.names = frozenset(s.name for s in self.message.signals)


def _not_its_signals(spec: _Spec, values: Mapping[str, Any]) -> str:
    """What is wrong with the signals given to encode *spec*'s message."""
    name = spec.message.name
    missing, unknown = sorted(spec.names - values.keys()), sorted(values.keys() - spec.names)
    parts = ([f"missing {', '.join(missing)}"] if missing else []) + (
        [f"no signal {', '.join(unknown)} in it"] if unknown else []
    )
    return f"{name}: {'; '.join(parts)} (its signals: {', '.join(sorted(spec.names))})"


def _counter_modulo(m: Message, name: str) -> int | None:
    """How many values the counter *name* of *m* takes: the DBC's range when it gives one."""
    s = next((s for s in m.signals if s.name == name), None)
    if s is None:
        return None
    if s.maximum is not None:
        return int(s.maximum) + 1
    return COUNTER_MODULO if s.length == 4 else 1 << s.length


class Codec:
    """One node's view of the protocol: its transmit counters and its receive checks.

    With a *binding* (hilrig.protocol.binding), the bound DBC's messages join hilrig's own,
    each with the protection the binding names; a name or an ID that both DBCs use is an
    error, since a frame on the bus could not say which it is. In hilrig's own DBC a
    message is protected by convention: a Counter signal, and a CRC signal for Profile 1.
    """

    def __init__(self, dbc_path: str | Path = DBC_PATH, max_delta: int = 3, binding: Binding | None = None) -> None:
        same = binding is not None and binding.dbc_path.resolve() == Path(dbc_path).resolve()
        # A binding of this DBC has it compiled already: it is not parsed a second time at start-up.
        self.db: Database = (
            binding.db if binding is not None and same else cantools.database.load_file(str(dbc_path), strict=True)  # type: ignore[assignment]
        )
        self.dbc_name = Path(dbc_path).name
        self._by_name: dict[str, _Spec] = {}
        #: The rig's own E-stop message, which an EmergencyStop is sent as and heard from.
        self._estop: BoundEstop | None = None
        #: By (arbitration ID, extended): a 29-bit ID and an 11-bit one of the same number are two frames.
        self._by_id: dict[tuple[int, bool], _Spec] = {}
        for m in self.db.messages:
            names = {s.name for s in m.signals}
            self._add(m, _Spec(m, "CRC" in names, _counter_modulo(m, "Counter"), _ranges(m)), self.dbc_name)
        if binding is not None:
            self._bind(binding, Path(dbc_path))
        self._tx_counter: dict[str, int] = {}
        self._rx_check: dict[str, CounterCheck] = {}
        self._max_delta = max_delta

    def _add(self, m: Message, spec: _Spec, source: str) -> None:
        key = (m.frame_id, bool(m.is_extended_frame))
        clash = self._by_name.get(m.name) or self._by_id.get(key)
        if clash is not None:
            raise ProtocolError(
                f"{source}: message {m.name} (0x{m.frame_id:X}) clashes with {clash.message.name}"
                f" (0x{clash.message.frame_id:X}) of {self.dbc_name}: on one bus, names and IDs must be unique"
            )
        self._by_name[m.name] = spec
        self._by_id[key] = spec

    def _bind(self, binding: Binding, own: Path) -> None:
        """Join the bound DBC's messages (unless it is this codec's own) with the binding's protection.

        The EmergencyStop moves to the binding's ID (checked free when the binding loaded);
        its layout stays this DBC's. Or, where the binding names the rig's own E-stop
        message, an EmergencyStop is sent as that message and heard from it, and hilrig's
        own ID is no E-stop on this bus.
        """
        estop = self._by_name.get("EmergencyStop")
        if estop is not None and binding.estop is not None:
            del self._by_id[(estop.message.frame_id, bool(estop.message.is_extended_frame))]
            self._estop = binding.estop
        elif estop is not None and (estop.message.frame_id, bool(estop.message.is_extended_frame)) != binding.estop_key:
            del self._by_id[(estop.message.frame_id, bool(estop.message.is_extended_frame))]
            moved = copy.copy(estop.message)  # the shared database keeps its own
            moved.frame_id, moved.is_extended_frame = binding.estop_key
            estop.message = moved
            self._by_id[binding.estop_key] = estop
        if binding.dbc_path.resolve() != own.resolve():
            for m in binding.db.messages:
                self._add(m, _Spec(m, False, None, _ranges(m)), binding.dbc_path.name)
        for b in binding.messages.values():
            spec = self._by_name[b.name]
            spec.protected = b.protection is Protection.E2E_P01
            spec.counter_modulo = _counter_modulo(spec.message, b.counter) if b.counter else None
            spec.counter, spec.crc = b.counter or "Counter", b.crc or "CRC"
            if b.data_id is not None:
                spec.data_id = b.data_id
        if self._estop is not None:
            self._by_name[self._estop.message.name].stop = self._estop

    def frame_id(self, name: str) -> int:
        return self._spec(self._as_sent(name, {})[0]).message.frame_id

    def _as_sent(self, name: str, signals: Mapping[str, float]) -> tuple[str, Mapping[str, float]]:
        """The message and signals *name* goes out as: an EmergencyStop in the rig's own layout, where bound."""
        if self._estop is not None and name == "EmergencyStop":
            return self._estop.message.name, self._estop.stop_signals
        return name, signals

    def _spec(self, name: str) -> _Spec:
        try:
            return self._by_name[name]
        except KeyError:
            raise ProtocolError(f"no message {name!r} in {self.dbc_name}; known: {', '.join(self._by_name)}") from None

    def encode(self, name: str, signals: Mapping[str, float], *, strict: bool = True) -> can.Message:
        """A can.Message for *name*; Counter and CRC are filled in here.

        Values outside a signal's range are saturated to it unless *strict* is False and
        the value is kept as is (cantools then raises if it does not fit the bits).
        """
        name, signals = self._as_sent(name, signals)
        spec = self._spec(name)
        values = dict(signals)
        if strict:
            for key, (lo, hi) in spec.ranges.items():
                v = values.get(key)
                if v is not None and not lo <= v <= hi:
                    values[key] = lo if v < lo else hi
        if spec.counter_modulo is not None:
            c = self._tx_counter.get(name, -1) + 1
            c %= spec.counter_modulo
            self._tx_counter[name] = c
            values[spec.counter] = c
        if spec.protected:
            values[spec.crc] = 0
        if values.keys() != spec.names:
            raise ProtocolError(_not_its_signals(spec, values))
        # The checks cantools' strict encoding makes are made here already (the signals are
        # the message's own, their values saturated into range), and cheaper: it checked them
        # again at 11 of an encode's 17 us here.
        data = bytearray(spec.message.encode(values, strict=False))
        if spec.protected:
            protect(data, spec.data_id)
        return self._message(spec, data)

    @staticmethod
    def _message(spec: _Spec, data: bytearray) -> can.Message:
        m = spec.message
        return can.Message(arbitration_id=m.frame_id, data=data, is_extended_id=bool(m.is_extended_frame))

    def counter_of(self, msg: can.Message) -> int:
        """The alive counter a frame of a counted message carries."""
        spec = self._by_id[(msg.arbitration_id, msg.is_extended_id)]
        values: dict[str, Any] = spec.message.decode(bytes(msg.data), decode_choices=False, scaling=False)  # type: ignore[assignment]
        return int(values[spec.counter])

    def with_counter(self, msg: can.Message, counter: int) -> can.Message:
        """*msg* with its alive counter set to *counter* (modulo), and a valid CRC: fault injection."""
        spec = self._by_id[(msg.arbitration_id, msg.is_extended_id)]
        m = spec.message
        values: dict[str, Any] = dict(m.decode(bytes(msg.data), decode_choices=False, scaling=False))  # type: ignore[arg-type]
        values[spec.counter] = counter % (spec.counter_modulo or 1)
        data = bytearray(m.encode(values, scaling=False, strict=False))
        if spec.protected:
            protect(data, spec.data_id)
        return self._message(spec, data)

    def skip_counter(self, name: str, by: int) -> None:
        """Advance the transmit counter of *name* by *by* frames that are never sent: fault injection."""
        spec = self._spec(name)
        if spec.counter_modulo is not None:
            self._tx_counter[name] = (self._tx_counter.get(name, -1) + by) % spec.counter_modulo

    def signal_range(self, name: str, signal: str) -> tuple[float, float]:
        return self._spec(name).ranges[signal]

    def decode(self, msg: can.Message, *, check_sequence: bool = True) -> Frame:
        """Decode *msg*; its E2E status says whether its data may be used.

        Raises ProtocolError for an unknown ID or a payload that does not fit the DBC.
        """
        spec = self._by_id.get((msg.arbitration_id, msg.is_extended_id))
        if spec is None:
            bits = "29-bit" if msg.is_extended_id else "11-bit"
            raise ProtocolError(f"unexpected {bits} frame ID 0x{msg.arbitration_id:X} (not in {self.dbc_name})")
        m = spec.message
        if len(msg.data) != m.length:
            raise ProtocolError(f"{m.name}: {len(msg.data)} data bytes, the DBC says {m.length}")
        signals: dict[str, Any] = m.decode(bytes(msg.data), decode_choices=False, scaling=True)  # type: ignore[assignment]
        status = E2EStatus.UNPROTECTED
        lost = 0
        if spec.protected and not crc_ok(msg.data, spec.data_id):
            return Frame(m.name, signals, E2EStatus.WRONGCRC, 0, msg.timestamp, m.frame_id)
        if check_sequence and spec.counter_modulo is not None:
            chk = self._rx_check.get(m.name)
            if chk is None:
                chk = self._rx_check[m.name] = CounterCheck(self._max_delta, spec.counter_modulo)
            res: CounterResult = chk.check(int(signals[spec.counter]))
            status, lost = res.status, res.lost
        if spec.stop is not None and spec.stop.says(signals):
            # The rig's own E-stop, at stop: heard as every node hears hilrig's. It names no sender.
            signals = {**signals, "Source": int(EmergencyStopSource.UNKNOWN), "Reason": 0}
            return Frame("EmergencyStop", signals, status, lost, msg.timestamp, m.frame_id)
        return Frame(m.name, signals, status, lost, msg.timestamp, m.frame_id)
