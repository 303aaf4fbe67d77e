"""The grid-world comparison's verdict claims a difference only where its uncertainty
allows: 4 runs never make GPFMORL "converge more often"."""

from __future__ import annotations

from typing import Any

import pytest

from gcs.commands.gridworld_study import verdict


def _result(runs: int, fractions: dict[str, float], medians: dict[str, float | None]) -> Any:
    return {
        "runs": runs,
        "algorithms": {
            name: {"converged_fraction": f, "median_episodes_to_converge": medians[name]}
            for name, f in fractions.items()
        },
    }


@pytest.mark.quick
@pytest.mark.parametrize(
    ("runs", "g", "o", "word"),
    [
        (4, 0.75, 0.25, "no clear difference in how often it converges"),
        (4, 1.0, 0.0, "converges more often"),  # 4/4 vs 0/4: intervals 51-100 % and 0-49 %
        (100, 0.72, 0.37, "converges more often"),
        (100, 0.72, 0.71, "no clear difference in how often it converges"),
        (100, 0.09, 0.39, "converges less often"),
    ],
)
def test_a_difference_is_claimed_only_when_the_intervals_do_not_overlap(
    runs: int, g: float, o: float, word: str
) -> None:
    text = verdict(
        _result(runs, {"gpfmorl": g, "moq": o, "mosarsa": o},
                {"gpfmorl": 76.0, "moq": 95.0, "mosarsa": None})
    )  # fmt: skip
    moq, mosarsa = text.split("; vs ")
    assert moq.startswith(f"vs moq: {word} (")
    assert f"of {runs} runs; 95 % intervals" in moq
    assert moq.endswith("median episodes to converge 76 vs 95")
    assert mosarsa.endswith("no median episodes to compare (a learner never converged)")
    assert "stronger" not in text and "faster" not in text
