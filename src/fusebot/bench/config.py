"""Every setting of a simulated run from one TOML file (``--config``), validated like a
scenario file: an unknown section or field, a wrong type, NaN or inf is one line naming it.

Sections (all optional; a field left out keeps its default):

.. code-block:: toml

    reader = "fcc"            # the world's RFID reader: a key of fusebot.sim.reader.READERS
    [reader_model]            # fields of that reader's ReaderModel, changed
    [channel]                 # fusebot.sim.rf_channel.ChannelConfig: the RF world
    [depth_noise]             # fusebot.sim.camera.DepthNoise: the camera
    [motion]                  # fusebot.sim.motion.MotionModel: the arm's timing
    [faults]                  # fusebot.sim.faults.Faults: what goes wrong (none by default)
    [episode]                 # fusebot.search.episode.EpisodeConfig: limits and perception
    [episode.localizer]       # fusebot.rf.LocalizerConfig: the searcher's localizer
    [perception.segmenter]    # fusebot.perception.DepthSegmenter
    [perception.grasps]       # fusebot.perception.AnalyticGrasps (learned_success = false:
                              # the geometric quality, without the grasp-success model)
    [perception.detector]     # fusebot.perception.ColorDetector

The world's sections (reader, channel, depth noise, motion, faults) and the searcher's (episode,
localizer, perception) are apart on purpose: setting one never sets the other.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import ConfigDict, ValidationError, create_model

from fusebot.perception import AnalyticGrasps, ColorDetector, DepthSegmenter, Perception
from fusebot.rf import LocalizerConfig
from fusebot.search.episode import EpisodeConfig
from fusebot.sim.camera import DepthNoise
from fusebot.sim.faults import Faults
from fusebot.sim.motion import MotionModel
from fusebot.sim.reader import DEFAULT_READER, READERS, ReaderModel
from fusebot.sim.rf_channel import ChannelConfig
from fusebot.validation import RANGE, InputError, first_error, read_toml

if TYPE_CHECKING:  # the world is built where a robot is made: a file is checked without it
    from fusebot.sim.generate import GeneratedWorld
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario


class ConfigError(InputError):
    """A configuration file that cannot be used; the message names the field."""


@dataclass(frozen=True)
class RunConfig:
    """The world's and the searcher's settings for a simulated run (defaults: the
    benchmark's).

    Attributes:
        reader: the world's RFID reader, a key of :data:`~fusebot.sim.reader.READERS`.
        reader_model: fields of that reader's :class:`~fusebot.sim.reader.ReaderModel`
            changed (plain values).
        channel, depth_noise, motion: the world's RF channel, depth camera and arm.
        faults: what goes wrong in the world (none by default).
        episode: the searcher's limits, perception and localizer settings.
        segmenter, grasps, detector: the searcher's default perception, tuned.
    """

    reader: str = DEFAULT_READER
    reader_model: tuple[tuple[str, object], ...] = ()
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    depth_noise: DepthNoise = field(default_factory=DepthNoise)
    motion: MotionModel = field(default_factory=MotionModel)
    faults: Faults = field(default_factory=Faults)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    segmenter: DepthSegmenter = field(default_factory=DepthSegmenter)
    grasps: AnalyticGrasps = field(default_factory=AnalyticGrasps)
    detector: ColorDetector = field(default_factory=ColorDetector)

    def reader_preset(self) -> ReaderModel:
        """The world's reader: the preset with :attr:`reader_model`'s changes."""
        return dataclasses.replace(READERS[self.reader], **dict(self.reader_model))

    def perception(self) -> Perception:
        return Perception(self.segmenter, self.grasps, self.detector)

    def sim_robot(self, scenario: Scenario, built: GeneratedWorld | None = None) -> SimRobot:
        """The simulated robot in ``scenario``'s world (a fork of ``built`` when given)
        with this run's reader, channel, depth noise, motion and faults."""
        from fusebot.sim.robot import SimRobot

        return SimRobot(scenario, self.depth_noise, self.motion, channel=self.channel,
                        built=built, reader=self.reader_preset(), faults=self.faults)

    def to_json(self) -> dict:
        """Plain JSON types; what every episode record carries."""
        out = dataclasses.asdict(self)
        out["reader_model"] = dict(self.reader_model)
        return json.loads(json.dumps(out, default=str))

    def label(self) -> str:
        """'' for the benchmark's settings, the reader's name when only it differs, else
        the reader's name and a digest of the settings (what a record's key carries, so
        runs with other settings never resume each other's episodes)."""
        if self == RunConfig():
            return ""
        if self == RunConfig(reader=self.reader):
            return self.reader
        digest = hashlib.sha256(json.dumps(self.to_json(), sort_keys=True).encode())
        return f"{self.reader}-{digest.hexdigest()[:8]}"


#: The world's TOML sections: name (a RunConfig field) -> the dataclass it fills.
SECTIONS = {"channel": ChannelConfig, "depth_noise": DepthNoise, "motion": MotionModel,
            "faults": Faults}
PERCEPTION = {"segmenter": DepthSegmenter, "grasps": AnalyticGrasps, "detector": ColorDetector}


def section_settings(config: RunConfig | None = None) -> dict[str, object]:
    """Every section a configuration file may have, by its name there ("episode.localizer"),
    with its settings in ``config`` (default: the benchmark's; the reader's model is the
    preset of its ``reader``)."""
    c = config or RunConfig()
    return {"reader_model": c.reader_preset(), **{name: getattr(c, name) for name in SECTIONS},
            "episode": c.episode, "episode.localizer": c.episode.localizer,
            **{f"perception.{name}": getattr(c, name) for name in PERCEPTION}}


def ranges_table() -> str:
    """Every number a configuration file may set, its default and its range (checked where
    it is read: :func:`fusebot.validation.check_ranges`), as the Markdown table
    ``docs/adapters.md`` shows."""
    rows = ["| setting | default | range |", "|---|---|---|"]
    for section, settings in section_settings().items():
        for f in dataclasses.fields(settings):
            bound = f.metadata.get(RANGE)
            if bound is not None:
                rows.append(f"| `[{section}] {f.name}` | {_shown(getattr(settings, f.name))} | "
                            f"{bound.text()} |")
    return "\n".join(rows)


def _shown(value) -> str:
    """A setting's value as the table shows it: numbers to 4 significant digits."""
    if isinstance(value, tuple):
        return "(" + ", ".join(_shown(v) for v in value[:3]) + (", ..." * (len(value) > 3)) + ")"
    return "none" if value is None else f"{value:.4g}"


def load_config(path: str | Path) -> RunConfig:
    """The run settings of the TOML file at ``path``.

    Raises:
        ConfigError: a missing or malformed file, an unknown section or field, a wrong type,
            NaN or inf; one line naming it.
    """
    return config_from_dict(read_toml(path, "config", ConfigError), str(path))


#: The top-level keys a run configuration may have.
CONFIG_KEYS = frozenset({"reader", "reader_model", "episode", "perception", *SECTIONS})


def config_from_dict(data: dict, source: str = "config") -> RunConfig:
    """Validate ``data`` (a parsed TOML file, see the module doc) into a :class:`RunConfig`."""
    data = dict(data)
    unknown = sorted(set(data) - CONFIG_KEYS)
    if unknown:
        raise ConfigError(f"{source}: {unknown[0]}: unknown section (known: "
                          f"{', '.join(sorted(CONFIG_KEYS))})")
    reader = data.get("reader", DEFAULT_READER)
    if not isinstance(reader, str) or reader not in READERS:
        raise ConfigError(f"{source}: reader: one of {', '.join(READERS)}, got {reader!r}")
    preset = READERS[reader]
    changes = _table(data, "reader_model", source)
    model = _validated(ReaderModel, {**dataclasses.asdict(preset), **changes},
                       f"{source}: reader_model")
    values = {"reader": reader,
              "reader_model": tuple((k, getattr(model, k)) for k in sorted(changes))}
    for name, cls in SECTIONS.items():
        values[name] = _validated(cls, _table(data, name, source), f"{source}: {name}")
    episode = _table(data, "episode", source)
    localizer = _validated(LocalizerConfig, _table(episode, "localizer", f"{source}: episode"),
                           f"{source}: episode.localizer")
    values["episode"] = _validated(EpisodeConfig, {**episode, "localizer": localizer},
                                   f"{source}: episode")
    perception = _table(data, "perception", source)
    unknown = sorted(set(perception) - set(PERCEPTION))
    if unknown:
        raise ConfigError(f"{source}: perception.{unknown[0]}: unknown section")
    for name, cls in PERCEPTION.items():
        values[name] = _validated(cls, _table(perception, name, f"{source}: perception"),
                                  f"{source}: perception.{name}")
    return RunConfig(**values)


def _table(data: dict, name: str, source: str) -> dict:
    value = data.pop(name, {}) if isinstance(data, dict) else {}
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {name}: expected a table")
    return value


def _validated(cls, values: dict, where: str):
    """``cls(**values)`` with every field type-checked by pydantic (unknown fields, wrong
    types, NaN and inf refused) and the dataclass's own checks."""
    hints = typing.get_type_hints(cls)
    fields = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = (f.default if f.default is not dataclasses.MISSING
                   else f.default_factory() if f.default_factory is not dataclasses.MISSING
                   else ...)
        fields[f.name] = (hints[f.name], default)
    model = create_model(cls.__name__, __config__=ConfigDict(
        extra="forbid", allow_inf_nan=False, arbitrary_types_allowed=True), **fields)
    for name, value in values.items():  # pydantic would take true as 1
        hint = fields.get(name, (bool,))[0]
        if isinstance(value, bool) and hint is not bool and bool not in typing.get_args(hint):
            kind = "a number" if hint in (int, float) else f"of type {hint}"
            raise ConfigError(f"{where}.{name}: a boolean ({str(value).lower()}) is not {kind}")
    try:
        checked = model.model_validate(values)
    except ValidationError as err:
        raise ConfigError(f"{where}.{first_error(err)}") from None
    try:
        return cls(**{name: getattr(checked, name) for name in fields})
    except (ValueError, TypeError) as err:
        raise ConfigError(f"{where}: {err}") from None


if __name__ == "__main__":  # python -m fusebot.bench.config: the table docs/adapters.md shows
    print(ranges_table())  # noqa: T201  (this module run as a script prints the table)
