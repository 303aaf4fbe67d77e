"""Fast training of the learners on a grid world's transition table.

The loop below is the plain form of every learner, read top to bottom; numba compiles it
(with the update rules from ``control.tabular`` and ``control.gpfmorl``) so one run steps at
millions of environment steps a second; ``run_threads`` runs many on every core and must
give the same result for the same seeds (a test checks it).

Randomness: each run owns one ``np.random.Generator``; every environment step draws exactly
``ROW_WIDTH`` uniforms from it, in this order: ``u_env`` (which outcome of the transition),
``u_eps`` (explore or not), ``u_act`` (which action), then one noise uniform per action slot
for GPFMORL's action modifier.

SARSA-style learners update a transition once the next action is chosen (at the start of
the next step); a transition cut by the step cap has no next action and is not updated.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from control import gpfmorl as gp
from control import tabular as tb
from control.gpfmorl import GpfmorlConfig
from control.tabular import MODEL_SUCCESSORS, TabularConfig
from sim._jit import compile_pure
from sim.gridworld.world import TransitionTable

__all__ = [
    "ALGORITHMS",
    "KERNELS",
    "PRESETS",
    "ROW_WIDTH",
    "LearnerSpec",
    "RunResult",
    "agent_arrays",
    "default_config",
    "family_of",
    "init_arrays",
    "run_single",
    "run_threads",
]

ALGORITHMS = ("gpfmorl", "gpfmorl-dyna", "moq", "mosarsa", "q", "q-dyna", "q-lambda", "sarsa",
              "sarsa-dyna", "sarsa-lambda")  # fmt: skip
# the learner each name runs: the "-dyna" names are their family's learner with planning on
# the learned model and the exploration floor, the "-lambda" names Q-learning and SARSA with
# eligibility traces, Watkins's Q(λ) and SARSA(λ) (PRESETS; docs/gridworld-study.md)
FAMILIES = {
    "gpfmorl-dyna": "gpfmorl",
    "q-dyna": "q",
    "q-lambda": "q",
    "sarsa-dyna": "sarsa",
    "sarsa-lambda": "sarsa",
}
CODES = {"q": 0, "sarsa": 1, "moq": 2, "mosarsa": 3, "gpfmorl": 4}
ROW_WIDTH = 7  # u_env, u_eps, u_act, 4 noise uniforms

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_pure = compile_pure(tb, gp)
KERNELS = _pure  # the compiled update and planning rules, for other loops (mo_learn)
_argmax_ties = _pure.argmax_ties
_dot = _pure.dot
_epsilon_greedy = _pure.epsilon_greedy
_q_update = _pure.q_update
_sarsa_update = _pure.sarsa_update
_q_lambda_update = _pure.q_lambda_update
_sarsa_lambda_update = _pure.sarsa_lambda_update
_moq_update = _pure.moq_update
_mosarsa_update = _pure.mosarsa_update
_scalarised_into = _pure.scalarised_into
_gp_act = _pure.act_crisp_into
_gp_update = _pure.update_crisp_into
_gp_update_per_action = _pure.update_per_action_crisp
_floor_probability = _pure.floor_probability
_gp_update_traces = _pure.update_traces_into
_gp_update_model = _pure.update_model_into
_gp_entropy = _pure.entropy_step
_count = _pure.count_transition
_new_model = _pure.new_model
_gp_plan = _pure.plan_state_into
_gp_objectives = _pure.objective_critics_step
_q_plan = _pure.plan_q_into


# The "-dyna" and "-lambda" learners' settings, tuned like every learner of the study
# (docs/gridworld-study.md)
PRESETS: dict[str, GpfmorlConfig | TabularConfig] = {
    "gpfmorl-dyna": GpfmorlConfig(
        actor_rate=0.2,
        critic_rate=0.05,
        loss_aversion=1.0,
        critic_init=1.0,
        planning=True,
        planning_critic="greedy",
        sampled_step=False,
        exploration_floor=0.3,
        floor_visits=1000.0,
        actor_decay=0.5,
    ),
    "q-dyna": TabularConfig(
        epsilon=0.05, planning=True, untried=0.0, exploration_floor=1.0, floor_visits=1000.0
    ),
    "sarsa-dyna": TabularConfig(
        epsilon=0.05, planning=True, untried=1.0, exploration_floor=1.0, floor_visits=1000.0
    ),
    "q-lambda": TabularConfig(alpha=0.05, epsilon=0.3, trace_decay=0.3, traces="accumulating"),
    "sarsa-lambda": TabularConfig(alpha=0.05, epsilon=0.3, trace_decay=0.3, traces="replacing"),
}


def family_of(name: str) -> str:
    """The learner a name runs (``gpfmorl-dyna`` → ``gpfmorl``)."""
    return FAMILIES.get(name, name)


def default_config(name: str) -> GpfmorlConfig | TabularConfig:
    """The settings a learner name starts from: its preset, or its family's defaults."""
    if name in PRESETS:
        return PRESETS[name]
    return GpfmorlConfig() if family_of(name) == "gpfmorl" else TabularConfig()


@dataclass(frozen=True)
class LearnerSpec:
    """Which learner and its hyperparameters (None: the name's defaults, default_config)."""

    algorithm: str
    tabular: TabularConfig = None  # type: ignore[assignment]
    gpfmorl: GpfmorlConfig = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(
                f"unknown algorithm {self.algorithm!r}; choose one of {', '.join(ALGORITHMS)}"
            )
        base = default_config(self.algorithm)
        if self.tabular is None:
            tab = base if isinstance(base, TabularConfig) else TabularConfig()
            object.__setattr__(self, "tabular", tab)
        if self.gpfmorl is None:
            gp_ = base if isinstance(base, GpfmorlConfig) else GpfmorlConfig()
            object.__setattr__(self, "gpfmorl", gp_)
        if self.tabular.planning and self.family not in ("q", "sarsa"):
            raise ValueError(
                f"planning is for q and sarsa (MOQ and MOSARSA equal them), not {self.family}"
            )
        if self.tabular.trace_decay > 0.0 and self.family not in ("q", "sarsa"):
            raise ValueError(
                f"trace_decay is for q and sarsa (MOQ and MOSARSA equal them), not {self.family}"
            )

    @property
    def family(self) -> str:
        return family_of(self.algorithm)

    @property
    def code(self) -> int:
        return CODES[self.family]

    def params(self) -> FloatArray:
        t, g = self.tabular, self.gpfmorl
        return np.array(
            [
                t.alpha,
                t.gamma,
                t.epsilon,
                t.tie_tol,
                g.gamma,
                g.actor_rate,
                g.critic_rate,
                g.loss_aversion,
                float(g.exploration_code),
                g.score_threshold,
                float(g.value_function_code),
                g.tie_tol,
                float(g.structure_code),
                g.exploration_floor,
                g.floor_visits,
                g.trace_decay,
                1.0 if g.td_target == "model" else 0.0,
                g.actor_entropy,
                1.0 if g.planning else 0.0,  # 18
                float(g.planning_sweeps),
                g.critic_init,  # 20: the value of an action never tried
                1.0 if g.planning_critic == "greedy" else 0.0,
                1.0 if g.sampled_step else 0.0,
                1.0 if t.planning else 0.0,  # 23: the tabular learners' planning
                float(t.planning_sweeps),
                t.untried,
                t.exploration_floor,
                t.floor_visits,
                g.actor_decay,  # 28
                t.trace_decay,  # 29: Q(λ), SARSA(λ)
                1.0 if t.traces == "accumulating" else 0.0,
            ]
        )

    def hyperparameters(self) -> dict[str, object]:
        if self.family == "gpfmorl":
            g = self.gpfmorl
            return {
                "gamma": g.gamma,
                "actor_rate": g.actor_rate,
                "critic_rate": g.critic_rate,
                "loss_aversion": g.loss_aversion,
                "value_function": g.value_function,
                "exploration": g.exploration,
                "score_threshold": g.score_threshold,
                "structure": g.structure,
                "critic_init": g.critic_init,
                "exploration_floor": g.exploration_floor,
                "floor_visits": g.floor_visits,
                "trace_decay": g.trace_decay,
                "td_target": g.td_target,
                "actor_entropy": g.actor_entropy,
                "planning": g.planning,
                "planning_sweeps": g.planning_sweeps,
                "sampled_step": g.sampled_step,
                "actor_decay": g.actor_decay,
                "planning_critic": g.planning_critic,
            }
        t = self.tabular
        return {"alpha": t.alpha, "gamma": t.gamma, "epsilon": t.epsilon, "tie_tol": t.tie_tol,
                "planning": t.planning, "planning_sweeps": t.planning_sweeps,
                "untried": t.untried, "exploration_floor": t.exploration_floor,
                "floor_visits": t.floor_visits, "trace_decay": t.trace_decay,
                "traces": t.traces}  # fmt: skip


@dataclass(frozen=True)
class RunResult:
    """One run's learning record and final agent."""

    steps: IntArray  # (E,) environment steps per episode
    returns: FloatArray  # (E, K) undiscounted return per objective
    greedy: npt.NDArray[np.int8]  # (E, S) greedy policy after each episode
    arrays: dict[str, FloatArray]  # final agent tables


def init_arrays(
    n_states: int, n_actions: int, n_obj: int, spec: LearnerSpec | None = None
) -> dict[str, FloatArray]:
    """Initial tables for every learner (the unused ones cost nothing).

    Everything starts at zero except GPFMORL's critic, which starts at ``critic_init``;
    ``visits`` counts each state's actions (GPFMORL's exploration floor reads it).
    """
    critic = spec.gpfmorl.critic_init if spec is not None else 0.0
    return {
        "visits": np.zeros(n_states),
        "q": np.zeros((n_states, n_actions)),
        "qk": np.zeros((n_states, n_actions, n_obj)),
        "w": np.zeros((n_states, n_actions)),
        "v": np.full(n_states, critic),
        "vk": np.zeros((n_states, n_obj)),
    }


def agent_arrays(spec: LearnerSpec, arrays: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """The tables that make up a trained agent of ``spec``'s learner."""
    keys = {"q": ("q",), "sarsa": ("q",), "moq": ("qk",), "mosarsa": ("qk",)}
    picked = {k: arrays[k] for k in keys.get(spec.family, ("w", "v", "vk"))}
    if spec.family == "gpfmorl" and spec.gpfmorl.structure == "per-action":
        picked["qa"] = arrays["q"]  # the per-action critics
    return picked


@numba.njit(cache=True)
def _act(algo, s, row, q, qk, weights, w, v, p, buf1, buf2, visits):  # type: ignore[no-untyped-def]
    if algo <= 1:
        if p[26] > 0.0 and row[1] < _floor_probability(p[26], p[27], visits[s]):
            return min(int(row[2] * q.shape[1]), q.shape[1] - 1)
        return _epsilon_greedy(q[s], row[1], row[2], p[2], p[3])
    if algo <= 3:
        sq = _scalarised_into(qk[s], weights, buf1)
        return _epsilon_greedy(sq, row[1], row[2], p[2], p[3])
    if p[13] > 0.0 and row[1] < _floor_probability(p[13], p[14], visits[s]):
        return min(int(row[2] * w.shape[1]), w.shape[1] - 1)
    return _gp_act(w, v, s, row[2], row[3:], int(p[8]), p[9], p[11], buf1, buf2)


@numba.njit(cache=True)
def _plan(algo, s, p, q, w, v, weights, model, buf, qbuf):  # type: ignore[no-untyped-def]
    if algo == 4:
        _gp_plan(w, v, model, weights, s, p[4], p[5], p[7], int(p[10]),
                 p[20], p[21] > 0.0, p[28], buf, qbuf)  # fmt: skip
    else:
        _q_plan(q, model, weights, s, p[1], p[25], algo == 1, p[2], qbuf)


@numba.njit(cache=True)
def _greedy_row(algo, q, qk, weights, w, out, tie_tol, buf):  # type: ignore[no-untyped-def]
    for s in range(out.shape[0]):
        if algo <= 1:
            vals = q[s]
        elif algo <= 3:
            vals = _scalarised_into(qk[s], weights, buf)
        else:
            vals = w[s]
        out[s] = _argmax_ties(vals, 0.0, tie_tol)


@numba.njit(cache=True, nogil=True)
def _run(  # type: ignore[no-untyped-def]
    algo,
    next_state,
    cum_prob,
    reward,
    terminal,
    start,
    weights,
    p,
    episodes,
    step_cap,
    rng,
    q,
    qk,
    w,
    v,
    vk,
    visits,
    out_steps,
    out_returns,
    out_greedy,
):
    n_obj = reward.shape[1]
    n_k = cum_prob.shape[2]
    row = np.empty(7)
    buf1 = np.empty(q.shape[1])
    buf2 = np.empty(q.shape[1])
    ev = np.zeros(w.shape[0])  # GPFMORL(λ)'s traces, zeroed each episode
    ew = np.zeros(w.shape)  # its actor's, or Q(λ)'s and SARSA(λ)'s
    lam = p[29] if algo <= 1 else 0.0
    accumulating = p[30] > 0.0
    planning = (algo == 4 and p[18] > 0.0) or (algo <= 1 and p[23] > 0.0)
    sweeps = int(p[19]) if algo == 4 else int(p[24])
    n_model = w.shape[0] if p[16] > 0.0 or planning else 1  # the learned model, when used
    qbuf = np.empty(w.shape[1])
    model = _new_model(n_model, w.shape[1], n_obj, MODEL_SUCCESSORS)
    for ep in range(episodes):
        ev[:] = 0.0
        ew[:] = 0.0
        s = start
        steps = 0
        pending = False
        ps = 0
        pa = 0
        while True:
            for j in range(7):
                row[j] = rng.random()
            a = _act(algo, s, row, q, qk, weights, w, v, p, buf1, buf2, visits)
            visits[s] += 1.0
            if pending:  # SARSA-style: (ps, pa) → s, now that a' = a is known
                if algo == 1 and lam > 0.0:
                    _sarsa_lambda_update(q, ew, ps, pa, _dot(reward[s], weights), s, a, False,
                                         p[0], p[1], lam, accumulating)  # fmt: skip
                elif algo == 1:
                    _sarsa_update(q, ps, pa, _dot(reward[s], weights), s, a, False, p[0], p[1])
                else:
                    _mosarsa_update(qk, ps, pa, reward[s], s, a, False, p[0], p[1])
                pending = False
            k = 0
            while k < n_k - 1 and row[0] >= cum_prob[s, a, k]:
                k += 1
            s2 = next_state[s, a, k]
            r = reward[s2]
            term = terminal[s2]
            steps += 1
            for j in range(n_obj):
                out_returns[ep, j] += r[j]
            if algo == 0 and lam > 0.0:
                _q_lambda_update(q, ew, s, a, _dot(r, weights), s2, term, p[0], p[1], lam,
                                 accumulating, p[3])  # fmt: skip
            elif algo == 0:
                _q_update(q, s, a, _dot(r, weights), s2, term, p[0], p[1])
            elif algo == 2:
                _moq_update(qk, weights, s, a, r, s2, term, p[0], p[1], p[3])
            elif algo == 4 and p[12] == 1.0:
                _gp_update_per_action(
                    w, q, v, vk, weights, s, a, r, s2, term, p[4], p[5], p[6], p[7], int(p[10])
                )
            elif algo == 4 and p[16] > 0.0:
                _gp_update_model(
                    w, v, vk, model, weights, s, a, r, s2, term,
                    p[4], p[5], p[6], p[7], int(p[10]), buf1,
                )  # fmt: skip
            elif algo == 4 and p[15] > 0.0:
                _gp_update_traces(
                    w, v, vk, ev, ew, weights, s, a, r, s2, term,
                    p[4], p[5], p[6], p[7], int(p[10]), p[15], buf1,
                )  # fmt: skip
            elif algo == 4:
                if p[22] > 0.0:
                    _gp_update(
                        w, v, vk, weights, s, a, r, s2, term,
                        p[4], p[5], p[6], p[7], int(p[10]), buf1,
                    )  # fmt: skip
                else:  # planning carries the critic and actor; the objectives' critics stay
                    _gp_objectives(vk, s, r, s2, 0.0 if term else p[4], p[6])
                if p[17] > 0.0:  # buf1 still holds π(· | s) from before the update
                    _gp_entropy(w, s, p[5] * p[17], buf1)
            elif term:
                if algo == 1 and lam > 0.0:
                    _sarsa_lambda_update(q, ew, s, a, _dot(r, weights), s2, 0, True, p[0], p[1],
                                         lam, accumulating)  # fmt: skip
                elif algo == 1:
                    _sarsa_update(q, s, a, _dot(r, weights), s2, 0, True, p[0], p[1])
                else:
                    _mosarsa_update(qk, s, a, r, s2, 0, True, p[0], p[1])
            else:
                pending = True
                ps = s
                pa = a
            if planning:  # the model learns the transition; the state just left is re-planned
                _count(model, s, a, r, s2, term)
                _plan(algo, s, p, q, w, v, weights, model, buf1, qbuf)
            s = s2
            if term or steps >= step_cap:
                break
        out_steps[ep] = steps
        if planning:  # Dyna-style sweeps over every state the model knows
            for _ in range(sweeps):
                for i in range(w.shape[0]):
                    _plan(algo, i, p, q, w, v, weights, model, buf1, qbuf)
        _greedy_row(algo, q, qk, weights, w, out_greedy[ep], p[3], buf1)


def run_single(
    table: TransitionTable,
    weights: FloatArray,
    spec: LearnerSpec,
    episodes: int,
    rng: np.random.Generator,
    arrays: dict[str, FloatArray] | None = None,
) -> RunResult:
    """Train one learner for ``episodes`` episodes from zero (or from ``arrays``)."""
    n_s, n_a = table.n_states, table.n_actions
    n_obj = table.reward.shape[1]
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if w.shape != (n_obj,):
        raise ValueError(f"need {n_obj} weights for this world, got {w.shape[0]}")
    tabs = arrays if arrays is not None else init_arrays(n_s, n_a, n_obj, spec)
    steps = np.zeros(episodes, dtype=np.int64)
    returns = np.zeros((episodes, n_obj))
    greedy = np.zeros((episodes, n_s), dtype=np.int8)
    _run(
        spec.code,
        table.next_state,
        table.cum_prob,
        table.reward,
        table.terminal,
        table.start,
        w,
        spec.params(),
        episodes,
        table.config.step_cap,
        rng,
        tabs["q"],
        tabs["qk"],
        tabs["w"],
        tabs["v"],
        tabs["vk"],
        tabs.setdefault("visits", np.zeros(n_s)),
        steps,
        returns,
        greedy,
    )
    return RunResult(steps, returns, greedy, agent_arrays(spec, tabs))


def run_threads(
    table: TransitionTable,
    weights: FloatArray,
    spec: LearnerSpec,
    episodes: int,
    rngs: list[np.random.Generator],
    workers: int | None = None,
) -> list[RunResult]:
    """Many runs at once on every core: the compiled loop releases the GIL.

    Run ``r`` is exactly ``run_single(…, rngs[r])``; threads only change when it runs.
    """
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    run_single(table, weights, spec, 1, np.random.default_rng(0))  # compile before threading
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        return list(pool.map(lambda rng: run_single(table, weights, spec, episodes, rng), rngs))
