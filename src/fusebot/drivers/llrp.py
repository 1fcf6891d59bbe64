"""A live LLRP reader (Impinj R420/R700 and compatible) through sllurp.

The reader inventories continuously once started; every tag report it streams becomes one
read in SI units (:class:`~fusebot.robot.RFIDReads`, ``antenna_m`` NaN: the reader does not
know where its antenna is; :class:`~fusebot.drivers.parts.PartsRobot` places it from the
arm's poses). The units at the boundary are an Impinj reader's over LLRP, the same as the
reader-log importer's (:data:`fusebot.adapters.reader_log.READER_UNITS` ``"impinj"``):
``ImpinjRFPhaseAngle`` 0-4095 over 2 pi, ``ImpinjPeakRSSI`` in centi-dBm,
``FirstSeenTimestampUTC`` in microseconds and a 1-based ``ChannelIndex`` into the region's
hop table.

sllurp handles the protocol: the capabilities, the power and mode tables, Impinj's
extensions, the ROSpec, keepalives, and a reconnect after a lost connection (it then
configures the reader again and restarts the inventory). Reads are kept across a
reconnect; a reader that holds its reports while disconnected (LLRP's
``HoldEventsAndReportsUponReconnect``) loses none.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

import numpy as np

from fusebot.adapters.reader_log import FCC_CHANNELS_HZ, READER_UNITS, ReaderUnits, reads_in_si
from fusebot.robot import RFIDReads, RobotError
from fusebot.validation import InputError

log = logging.getLogger(__name__)

#: The fields each tag report must hold (sllurp's names), what the reader is asked for.
REPORT_FIELDS = ("EPC-96", "AntennaID", "ChannelIndex", "FirstSeenTimestampUTC",
                 "ImpinjRFPhaseAngle", "ImpinjPeakRSSI")


def _not_a_split_header(record: logging.LogRecord) -> bool:
    """sllurp warns whenever a TCP read ends inside a message header, which it then reads
    whole from the next: routine on a busy link, not a problem; those warnings go."""
    return not record.getMessage().startswith("Too few bytes")


#: sllurp's socket threads (their idents) of the connections :meth:`LLRPReader.stop`
#: closed without waiting for the reader's goodbye.
_HUNG_UP: set[int] = set()


#: What sllurp's socket thread logs, with a traceback, when the connection it reads is
#: closed under it: ``recv`` fails, or ``select`` is handed the closed socket (which of
#: the two depends on where the thread is when the hang-up lands).
_CLOSED_UNDER_IT = ("Disconnected from server", "Exception encountered in main loop")


def _not_our_hang_up(record: logging.LogRecord) -> bool:
    """After our own hang-up, sllurp's report of a connection closed under it is no lost
    reader: it goes."""
    message = record.getMessage()
    return not (record.thread in _HUNG_UP and any(m in message for m in _CLOSED_UNDER_IT))


@dataclass(frozen=True)
class ReaderSettings:
    """How to reach and configure the reader.

    Attributes:
        host: the reader's address.
        port: its LLRP port (5084 by the standard).
        antennas: the 1-based antenna ports to inventory on.
        tx_power_dbm: transmit power, the nearest the reader's table holds (None: its
            maximum).
        channels_hz: the region's hop table, Hz, which a report's ``ChannelIndex``
            indexes (the FCC table by default; ETSI:
            :data:`fusebot.adapters.reader_log.ETSI_CHANNELS_HZ`).
        hop_table_id: the reader's hop table to use.
        timeout_s: how long to wait for the reader to connect and start, seconds.
        reconnect_retries: connection attempts after a lost connection.
    """

    host: str
    port: int = 5084
    antennas: tuple[int, ...] = (1,)
    tx_power_dbm: float | None = None
    channels_hz: tuple[float, ...] = FCC_CHANNELS_HZ
    hop_table_id: int = 1
    timeout_s: float = 10.0
    reconnect_retries: int = 5

    def __post_init__(self) -> None:
        if not self.antennas or any(not 1 <= a <= 65535 for a in self.antennas):
            raise InputError(f"antennas: expected 1-based ports, got {self.antennas}")
        if self.tx_power_dbm is not None and not np.isfinite(self.tx_power_dbm):
            raise InputError(f"tx_power_dbm: must be finite, got {self.tx_power_dbm}")
        if not self.channels_hz or not all(np.isfinite(f) and f > 0 for f in self.channels_hz):
            raise InputError("channels_hz: expected positive frequencies")
        if not (np.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise InputError(f"timeout_s: must be positive, got {self.timeout_s}")

    def sllurp_config(self) -> dict:
        """The settings as sllurp's reader configuration."""
        config = {
            "antennas": list(self.antennas), "report_every_n_tags": 1, "reconnect": True,
            "reconnect_retries": self.reconnect_retries, "start_inventory": True,
            "tag_content_selector": {
                "EnableAntennaID": True, "EnableChannelIndex": True, "EnablePeakRSSI": True,
                "EnableFirstSeenTimestamp": True, "EnableLastSeenTimestamp": False,
                "EnableTagSeenCount": False},
            "impinj_tag_content_selector": {"EnableRFPhaseAngle": True, "EnablePeakRSSI": True,
                                            "EnableRFDopplerFrequency": False},
            "frequencies": {"HopTableId": self.hop_table_id, "Automatic": False,
                            "Channelist": list(range(1, len(self.channels_hz) + 1))},
        }
        if self.tx_power_dbm is None:
            config["tx_power"] = 0  # sllurp: the table's maximum
        else:
            config["tx_power_dbm"] = {a: self.tx_power_dbm for a in self.antennas}
        return config


@dataclass
class ReportCounts:
    """What the reader has streamed so far.

    Attributes:
        reads: tag reports taken as reads.
        malformed: tag reports that could not be read (a field missing or out of range);
            each is logged once, with the field.
        connections: how many times the reader connected and started inventorying.
    """

    reads: int = 0
    malformed: int = 0
    connections: int = 0


class LLRPReader:
    """An LLRP reader streaming reads; use as a context manager, or :meth:`start` and
    :meth:`stop`. Thread-safe: sllurp's thread appends, :meth:`reads` drains."""

    def __init__(self, settings: ReaderSettings, units: ReaderUnits = READER_UNITS["impinj"]):
        self.settings = settings
        self._units = units
        self._lock = threading.Lock()
        self._rows: list[tuple] = []
        self._last_report_s = time.monotonic()
        self._inventorying = threading.Event()
        self.counts = ReportCounts()
        self._problems: set[str] = set()  # each kind of malformed report is logged once
        self._client = None

    def start(self) -> LLRPReader:
        """Connect, configure, and wait until the reader inventories.

        Raises:
            RobotError: the reader did not start within ``settings.timeout_s``.
        """
        from sllurp.llrp import LLRPReaderConfig, LLRPReaderState

        s = self.settings
        sllurp_log = logging.getLogger("sllurp.llrp")
        for quiet in (_not_a_split_header, _not_our_hang_up):
            if quiet not in sllurp_log.filters:
                sllurp_log.addFilter(quiet)
        self._client = _client_class()(s.host, s.port, LLRPReaderConfig(s.sllurp_config()),
                                       timeout=s.timeout_s)
        self._client.add_tag_report_callback(self._on_reports)
        self._client.add_state_callback(LLRPReaderState.STATE_INVENTORYING, self._on_inventorying)
        self._client.add_state_callback(LLRPReaderState.STATE_DISCONNECTED,
                                        lambda *_: self._inventorying.clear())
        try:
            self._client.connect()
        except OSError as err:
            raise RobotError(f"reader {s.host}:{s.port}: cannot connect ({err})") from err
        if not self._inventorying.wait(s.timeout_s):
            self.stop()
            raise RobotError(f"reader {s.host}:{s.port}: did not start inventorying within "
                             f"{s.timeout_s:g} s")
        return self

    def stop(self, polite: bool = True) -> None:
        """Stop the inventory and disconnect: ``polite``, waiting up to
        ``settings.timeout_s`` for the reader to confirm; else at once (an interrupt: a
        report it cut short on the wire would leave the answer unheard for the whole
        timeout). The connection is closed either way."""
        if self._client is not None:
            if polite:
                self._client.disconnect(timeout=self.settings.timeout_s)
            elif self._client._socket_thread is not None:
                _HUNG_UP.add(self._client._socket_thread.ident)
            self._client.hard_disconnect()  # what the polite stop did not close, if anything
            self._client.join(self.settings.timeout_s)
            self._client = None
            self._inventorying.clear()

    def __enter__(self) -> LLRPReader:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self.stop(polite=exc_type is None)

    @property
    def inventorying(self) -> bool:
        return self._inventorying.is_set()

    def reads(self) -> RFIDReads:
        """Every read reported since the last call, in time order (``antenna_m`` NaN)."""
        with self._lock:
            rows, self._rows = self._rows, []
        if not rows:
            return RFIDReads.empty()
        reads = reads_in_si(*zip(*rows, strict=True), self._units)
        return reads.select(np.argsort(reads.timestamp_s, kind="stable"))

    def wait_quiet(self, quiet_s: float = 0.1, timeout_s: float = 5.0) -> bool:
        """Wait until the reader inventories and has reported nothing for ``quiet_s``
        since the call or its last report, whichever is later (the last reports of a move
        have arrived); False if ``timeout_s`` passed first."""
        start = time.monotonic()
        end = start + timeout_s
        while time.monotonic() < end:
            with self._lock:
                quiet = time.monotonic() - max(self._last_report_s, start) >= quiet_s
            if quiet and self._inventorying.is_set():
                return True
            time.sleep(quiet_s / 4)
        return False

    # -- sllurp's thread ------------------------------------------------------------------------
    def _on_inventorying(self, *_: object) -> None:
        self.counts.connections += 1
        self._inventorying.set()

    def _on_reports(self, _client: object, reports: list[dict]) -> None:
        rows = []
        for report in reports:
            try:
                rows.append(self._row(report))
            except MalformedReport as err:
                self.counts.malformed += 1
                if err.field not in self._problems:  # one line per field at fault
                    log.warning("reader: a tag report not read: %s", err)
                    self._problems.add(err.field)
        with self._lock:
            self._rows.extend(rows)
            self.counts.reads += len(rows)
            self._last_report_s = time.monotonic()

    def _row(self, report: dict) -> tuple:
        """(epc, antenna, frequency Hz, phase, rssi, timestamp) in the reader's units."""
        missing = [k for k in REPORT_FIELDS if k not in report]
        if missing:
            raise MalformedReport(missing[0], "missing")
        channels = self.settings.channels_hz
        index = report["ChannelIndex"]
        if not 1 <= index <= len(channels):
            raise MalformedReport("ChannelIndex", f"{index} outside the hop table "
                                                  f"(1-{len(channels)})")
        steps = round(self._units.phase_period_rad / self._units.phase_rad)
        if not 0 <= report["ImpinjRFPhaseAngle"] < steps:
            raise MalformedReport("ImpinjRFPhaseAngle",
                                  f"{report['ImpinjRFPhaseAngle']} outside 0-{steps - 1}")
        epc = report["EPC-96"]
        epc = epc.decode() if isinstance(epc, bytes) else str(epc)
        return (epc.upper(), report["AntennaID"], channels[index - 1],
                report["ImpinjRFPhaseAngle"], report["ImpinjPeakRSSI"],
                report["FirstSeenTimestampUTC"])


def _client_class():
    """sllurp's reader client, but one whose failed connection attempts close their socket
    (sllurp 3.0.5 drops it open, on the first attempt and on every reconnect)."""
    import socket

    from sllurp.llrp import LLRPReaderClient, ReaderConfigurationError

    class Client(LLRPReaderClient):
        def _connect_socket(self):
            if self._socket:
                raise ReaderConfigurationError("Already connected")
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            try:
                sock.settimeout(self._socktimeout)
                sock.connect((self._host, self._port))
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            except OSError:
                sock.close()
                raise
            self._socket = sock
            log.info("reader: connected to %s:%s", self._host, self._port)
            return True

    return Client


class MalformedReport(InputError):
    """A tag report that cannot become a read: ``field`` is missing or out of range."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
