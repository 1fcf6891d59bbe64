"""An LLRP reader on loopback, for testing a client without hardware.

It answers like a 4-port Impinj reader in the FCC region: a connection event, its
capabilities (power table, the 50-channel hop table, one RF mode), the configuration and
ROSpec messages a client sends, Impinj's extensions (phase angle and peak RSSI in each tag
report), keepalives; and it streams an ``RO_ACCESS_REPORT`` per read that it is given
(:meth:`LLRPEmulator.emit`). Every message both ways goes through pyllrp's codec, a
second implementation of the protocol besides the client's own (sllurp), so a
misreading of the standard by one of them shows instead of cancelling out.

Reports emitted while no client is inventorying are held and sent once a client starts
an ROSpec again, as a reader that holds events and reports upon reconnect does (LLRP's
``HoldEventsAndReportsUponReconnect``; Impinj readers buffer reports the same way).
"""

from __future__ import annotations

import logging
import socket
import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pyllrp import pyllrp as llrp

from fusebot.adapters.reader_log import FCC_CHANNELS_HZ, READER_UNITS, channel_indices
from fusebot.robot import RFIDReads

log = logging.getLogger(__name__)

#: Impinj's IANA enterprise number, the vendor of its LLRP extensions.
IMPINJ_VENDOR = 25882
#: The units the emulated reader reports in: an Impinj reader's over LLRP.
IMPINJ = READER_UNITS["impinj"]


@dataclass(frozen=True)
class TagReport:
    """One read as an Impinj reader reports it over LLRP, in its own units.

    Attributes:
        epc: the 96-bit EPC, 24 hex digits.
        antenna_id: 1-based antenna port (``AntennaID``).
        channel_index: 1-based index into the hop table (``ChannelIndex``).
        phase: ``ImpinjRFPhaseAngle``, 0-4095 over 2 pi.
        rssi_centi_dbm: ``ImpinjPeakRSSI``, 1/100 dBm.
        first_seen_us: ``FirstSeenTimestampUTC``, microseconds on the reader's clock.
    """

    epc: str
    antenna_id: int
    channel_index: int
    phase: int
    rssi_centi_dbm: int
    first_seen_us: int


class LLRPEmulator:
    """A reader listening on ``host``:``port`` (port 0: any free one, see :attr:`address`),
    one client at a time. Use as a context manager, or call :meth:`start` and
    :meth:`stop`."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, n_antennas: int = 4,
                 channels_hz: Sequence[float] = FCC_CHANNELS_HZ) -> None:
        self._server = socket.create_server((host, port))
        self._server.settimeout(0.2)
        self.n_antennas = n_antennas
        self.channels_hz = tuple(channels_hz)
        self._held: deque[TagReport] = deque()
        self._lock = threading.Lock()  # the held reports, the client and its state
        self._client: socket.socket | None = None
        self._inventorying = False
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="llrp-emulator", daemon=True)
        self.connections = 0  # how many clients have connected, for tests

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the reader listens on."""
        return self._server.getsockname()[:2]

    def start(self) -> LLRPEmulator:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopping.set()
        self._thread.join(timeout=5.0)
        self._server.close()

    def __enter__(self) -> LLRPEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def emit(self, reports: Sequence[TagReport]) -> None:
        """Report ``reports`` now (one ``RO_ACCESS_REPORT`` each), or hold them until a
        client inventories."""
        with self._lock:
            self._held.extend(reports)
            self._flush()

    def drop_connection(self) -> None:
        """Close the client's connection abruptly, as a pulled cable or a reader reboot."""
        with self._lock:
            if self._client is not None:
                self._client.shutdown(socket.SHUT_RDWR)

    def send_raw(self, data: bytes) -> None:
        """Send ``data`` to the client as they are (a malformed message, for tests)."""
        with self._lock:
            if self._client is not None:
                self._client.sendall(data)

    # -- the reader's side of the protocol ----------------------------------------------------
    def _serve(self) -> None:
        while not self._stopping.is_set():
            try:
                conn, _ = self._server.accept()
            except TimeoutError:
                continue
            conn.settimeout(0.2)
            with self._lock:
                self._client, self._inventorying = conn, False
                self.connections += 1
            try:
                self._send(llrp.READER_EVENT_NOTIFICATION_Message(Parameters=[
                    llrp.ReaderEventNotificationData_Parameter(Parameters=[
                        llrp.UTCTimestamp_Parameter(Microseconds=0),
                        llrp.ConnectionAttemptEvent_Parameter(
                            Status=llrp.ConnectionAttemptStatusType.Success)])]))
                self._converse(conn)
            except (OSError, RuntimeError) as err:  # the client went away
                log.debug("llrp emulator: connection ended: %s", err)
            finally:
                with self._lock:
                    self._client, self._inventorying = None, False
                conn.close()

    def _converse(self, conn: socket.socket) -> None:
        """Answer the client's messages until it closes the connection; an ROSpec starts
        when started, or when enabled if its start trigger is immediate."""
        immediate = False
        while not self._stopping.is_set():
            try:
                message = llrp.UnpackMessageFromSocket(conn)
            except TimeoutError:
                continue
            name = type(message).__name__
            if name == "ADD_ROSPEC_Message":
                trigger = message.getFirstParameterByClass(llrp.ROSpecStartTrigger_Parameter)
                immediate = trigger.ROSpecStartTriggerType == llrp.ROSpecStartTriggerType.Immediate
            starts = name == "START_ROSPEC_Message" or (name == "ENABLE_ROSPEC_Message"
                                                       and immediate)
            reply = self._reply(message)
            with self._lock:  # the reply, then any held reports: nothing emitted between
                if reply is not None:
                    self._send(reply)
                if starts:
                    self._inventorying = True
                    self._flush()
                elif name in ("STOP_ROSPEC_Message", "DELETE_ROSPEC_Message",
                              "DISABLE_ROSPEC_Message"):
                    self._inventorying = False
            if name == "CLOSE_CONNECTION_Message":
                return

    def _reply(self, message) -> object | None:
        """The reader's answer to ``message``, or None (it needs none)."""
        name = type(message).__name__.removesuffix("_Message")
        if name == "GET_READER_CAPABILITIES":
            return self._capabilities(message.MessageID)
        if name in ("ENABLE_EVENTS_AND_REPORTS", "KEEPALIVE_ACK"):
            return None
        if name == "IMPINJ_ENABLE_EXTENSIONS":
            return llrp.IMPINJ_ENABLE_EXTENSIONS_RESPONSE_Message(
                MessageID=message.MessageID, Parameters=[_success()])
        response = getattr(llrp, f"{name}_RESPONSE_Message", None)
        if response is None:  # a message a reader does not answer with a response
            return llrp.ERROR_MESSAGE_Message(MessageID=message.MessageID, Parameters=[
                llrp.LLRPStatus_Parameter(StatusCode=llrp.StatusCode.M_UnsupportedMessage,
                                          ErrorDescription=f"unsupported: {name}")])
        return response(MessageID=message.MessageID, Parameters=[_success()])

    def _capabilities(self, message_id: int):
        power = [llrp.TransmitPowerLevelTableEntry_Parameter(Index=i + 1,
                                                             TransmitPowerValue=1000 + 25 * i)
                 for i in range(81)]  # 10.00-30.00 dBm by 0.25 dB
        hop = llrp.FrequencyHopTable_Parameter(
            HopTableID=1, Frequency=[round(f / 1e3) for f in self.channels_hz])
        mode = llrp.C1G2UHFRFModeTableEntry_Parameter(
            ModeIdentifier=1002, DRValue=True, EPCHAGTCConformance=False,
            MValue=llrp.C1G2MValue.MV_4,
            ForwardLinkModulation=llrp.C1G2ForwardLinkModulation.PR_ASK,
            SpectralMaskIndicator=llrp.C1G2SpectralMaskIndicator.MI, BDRValue=320000,
            PIEValue=2000, MinTariValue=20000, MaxTariValue=20000, StepTariValue=0)
        band = llrp.UHFBandCapabilities_Parameter(Parameters=[
            *power, llrp.FrequencyInformation_Parameter(Hopping=True, Parameters=[hop]),
            llrp.C1G2UHFRFModeTable_Parameter(Parameters=[mode])])
        antennas = [llrp.PerAntennaAirProtocol_Parameter(AntennaID=a + 1, ProtocolID=[1])
                    for a in range(self.n_antennas)]
        general = llrp.GeneralDeviceCapabilities_Parameter(
            MaxNumberOfAntennaSupported=self.n_antennas, CanSetAntennaProperties=False,
            HasUTCClockCapability=True, DeviceManufacturerName=IMPINJ_VENDOR, ModelName=2001002,
            ReaderFirmwareVersion="fusebot-emulator", Parameters=[
                llrp.ReceiveSensitivityTableEntry_Parameter(Index=1, ReceiveSensitivityValue=0),
                llrp.GPIOCapabilities_Parameter(NumGPIs=0, NumGPOs=0), *antennas])
        llrp_caps = llrp.LLRPCapabilities_Parameter(
            CanDoRFSurvey=False, CanReportBufferFillWarning=False,
            SupportsClientRequestOpSpec=False, CanDoTagInventoryStateAwareSingulation=False,
            SupportsEventAndReportHolding=True, MaxNumPriorityLevelsSupported=1,
            ClientRequestOpSpecTimeout=0, MaxNumROSpecs=1, MaxNumSpecsPerROSpec=1,
            MaxNumInventoryParameterSpecsPerAISpec=1, MaxNumAccessSpecs=1,
            MaxNumOpSpecsPerAccessSpec=1)
        return llrp.GET_READER_CAPABILITIES_RESPONSE_Message(MessageID=message_id, Parameters=[
            _success(), general, llrp_caps,
            llrp.RegulatoryCapabilities_Parameter(CountryCode=840, CommunicationsStandard=1,
                                                  Parameters=[band]),
            llrp.C1G2LLRPCapabilities_Parameter(CanSupportBlockErase=False,
                                                CanSupportBlockWrite=False,
                                                MaxNumSelectFiltersPerQuery=1)])

    def _flush(self) -> None:
        """Send the held reports if a client inventories (the caller holds the lock)."""
        while self._inventorying and self._held:
            report = self._held[0]
            try:
                self._send(_access_report(report))
            except OSError:
                return  # kept for the next client
            self._held.popleft()

    def _send(self, message) -> None:
        client = self._client
        if client is None:
            raise OSError("no client")
        client.sendall(llrp.PackMessage(message).tobytes())


def _success():
    return llrp.LLRPStatus_Parameter(StatusCode=llrp.StatusCode.M_Success, ErrorDescription="")


def _access_report(report: TagReport):
    """The ``RO_ACCESS_REPORT`` of one read, with Impinj's phase and peak RSSI."""
    data = llrp.TagReportData_Parameter(Parameters=[
        llrp.EPC_96_Parameter(EPC=int(report.epc, 16)),
        llrp.AntennaID_Parameter(AntennaID=report.antenna_id),
        llrp.PeakRSSI_Parameter(PeakRSSI=max(-128, min(127, round(report.rssi_centi_dbm / 100)))),
        llrp.ChannelIndex_Parameter(ChannelIndex=report.channel_index),
        llrp.FirstSeenTimestampUTC_Parameter(Microseconds=report.first_seen_us),
        llrp.ImpinjRFPhaseAngle_Parameter(PhaseAngle=report.phase),
        llrp.ImpinjPeakRSSI_Parameter(RSSI=report.rssi_centi_dbm)])
    return llrp.RO_ACCESS_REPORT_Message(Parameters=[data])



def reports_of(reads: RFIDReads, channels_hz: Sequence[float] = FCC_CHANNELS_HZ,
               epoch_us: int = 0) -> list[TagReport]:
    """``reads`` (SI units, every frequency in ``channels_hz``) as the reader reports them
    (:data:`IMPINJ` units, the driver's): phase and RSSI rounded to its steps, timestamps
    to microseconds after ``epoch_us``.

    Raises:
        ValueError: a read's frequency is not a channel of the table.
    """
    u = IMPINJ
    index = channel_indices(reads.frequency_hz, channels_hz)
    steps = round(u.phase_period_rad / u.phase_rad)
    phase = np.round(np.mod(reads.phase_rad, u.phase_period_rad) / u.phase_rad).astype(int)
    return [TagReport(str(reads.epc[i]), int(reads.antenna_port[i]) + u.first_antenna,
                      int(index[i]), int(phase[i]) % steps,
                      round(float(reads.rssi_dbm[i]) / u.rssi_db),
                      epoch_us + round(float(reads.timestamp_s[i]) / u.timestamp_s))
            for i in range(len(reads))]
