"""The validated form of an experiment config: frozen dataclasses (see
:mod:`nlpik.experiments.config`)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from functools import cached_property

EXECUTORS = ("serial", "process", "dask")
GENERATORS = ("reachable", "beyond", "conflict", "file")
START_KINDS = ("rest", "random", "given")


@dataclass(frozen=True)
class ExperimentSpec:
    """The ``[experiment]`` table."""

    name: str
    description: str = ""
    repetitions: int = 1
    time_limit: float = 10.0  # [s] per solve, passed to every back end as its time_limit setting
    # iteration cap of every back end whose [[solvers]] entry sets none: one budget for all
    max_iter: int = 1000
    tolerances: dict = field(default_factory=dict)  # success tolerances by error measure
    executor: str = "serial"
    workers: int = 0  # 0: all cores
    timeout_factor: float = (
        3.0  # a case is killed after time_limit * factor + margin (process executor)
    )
    timeout_margin: float = 10.0  # [s]
    build_timeout: float = 600.0  # [s] allowed for building one problem in a worker
    chunk_size: int = 500  # result rows per part file (a part is also written every chunk_seconds)
    chunk_seconds: float = 5.0
    history: bool = True  # record per-iteration history
    time_evals: bool = False  # time every CasADi evaluation (nlpsol back ends report theirs anyway)
    #: Equal start terms: True gives every back end random restarts within its time limit, False
    #: a single start (auto and fastpath with ``restarts = false``); None leaves each its own.
    restarts: bool | None = None


@dataclass(frozen=True)
class ReportSpec:
    """The ``[report]`` table: how the study's statistics count times (None: the study's rule,
    :func:`nlpik.reports.rates.time_rule`)."""

    shift: float | None = None  # [s] shift of the shifted geometric means, > 0
    penalty: float | None = None  # [s] the time each failure counts at, >= every time limit


@dataclass(frozen=True)
class FigureSpec:
    """One figure: a built-in name with params, or a file (absolute path)."""

    label: str
    source: str
    params: dict
    dof: int
    sites: tuple[str, ...]
    dof_names: tuple[str, ...]
    #: A URDF's links that are not sites (``Figure.meta["links_not_sites"]``), for the "no site"
    #: message's all_links hint.
    links_not_sites: tuple[str, ...] = ()


@dataclass(frozen=True)
class GoalSetSpec:
    """One ``[[goal_sets]]`` entry (template goals as dicts; file targets as goal tables)."""

    name: str
    figures: tuple[str, ...]
    template: tuple[dict, ...]
    generator: str
    targets: int
    seed: int
    hard: tuple[int, ...]
    linear: tuple[dict, ...]
    equal: tuple[tuple[str, ...], ...]
    tolerances: dict
    hard_tolerance: float
    factor: float
    file: str | None = None
    file_targets: tuple[tuple[dict, ...], ...] = ()
    #: What this goal set's entry swept, and to what ({"w0": 10.0, "position": 1e-4}); {} for none.
    swept: dict = field(default_factory=dict)
    #: Run its targets as batches (:mod:`~nlpik.experiments.batches`): {} for no, else the batch's
    #: options (``block``, ``starts``).
    batch: dict = field(default_factory=dict)

    @property
    def n_goals(self) -> int:
        """Goals per target (soft + hard); ``conflict`` pairs every template goal with a second."""
        if self.generator == "file":
            return len(self.file_targets[0])
        return len(self.template) * (2 if self.generator == "conflict" else 1)


@dataclass(frozen=True)
class StartSpec:
    """One start configuration: ``rest``, ``random`` (seeded) or ``given`` (q per figure label)."""

    kind: str
    seed: int = -1
    q: dict = field(default_factory=dict)

    @property
    def token(self) -> str:
        """The start's part of a case_id: ``rest``, ``random<seed>``, ``given``."""
        return f"random{self.seed}" if self.kind == "random" else self.kind


@dataclass(frozen=True)
class SolverSpec:
    """One solver setting combination: back-end name, label (unique) and resolved settings."""

    name: str
    label: str
    settings: dict
    swept: dict

    @cached_property
    def settings_json(self) -> str:
        """The resolved settings as canonical JSON (sorted keys; non-JSON values by repr): each
        case's ``settings`` column, made once per solver label, not once per case."""
        return json.dumps(self.settings, sort_keys=True, default=repr)


@dataclass(frozen=True)
class Config:
    """A validated experiment config.  ``text`` is the TOML as given; ``raw`` the data after
    overrides."""

    path: str
    text: str
    overrides: tuple[str, ...]
    raw: dict
    experiment: ExperimentSpec
    figures: tuple[FigureSpec, ...]
    goal_sets: tuple[GoalSetSpec, ...]
    starts: tuple[StartSpec, ...]
    solvers: tuple[SolverSpec, ...]
    report: ReportSpec = field(default_factory=ReportSpec)

    def figure(self, label: str) -> FigureSpec:
        """The figure labelled ``label``."""
        return {f.label: f for f in self.figures}[label]

    def resolved(self) -> dict:
        """The config as expanded and resolved (JSON-ready), for run.json."""
        return {
            "experiment": asdict(self.experiment),
            "figures": [
                {k: v for k, v in asdict(f).items() if k != "dof_names"} for f in self.figures
            ],
            "goal_sets": [asdict(g) for g in self.goal_sets],
            "starts": [asdict(s) for s in self.starts],
            "solvers": [asdict(s) for s in self.solvers],
            "report": asdict(self.report),
        }
