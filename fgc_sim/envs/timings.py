"""Wall-clock timings carried in ``info`` without breaking determinism checks."""

from __future__ import annotations

from collections.abc import Iterator, Mapping


class Timings(Mapping[str, float]):
    """Read-only mapping of phase -> seconds.

    Timings are measurements of the machine, not state of the environment: two
    ``Timings`` compare equal when they time the same phases, whatever the seconds. This
    keeps Gymnasium's step-determinism check (which compares ``info``) meaningful while
    ``info["timings"]`` still reports real numbers.
    """

    def __init__(self, values: Mapping[str, float]):
        self._values = {k: float(v) for k, v in values.items()}

    def __getitem__(self, key: str) -> float:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Timings) and self._values.keys() == other._values.keys()

    def __hash__(self) -> int:
        return hash(tuple(sorted(self._values)))

    def __repr__(self) -> str:
        return "Timings(" + ", ".join(f"{k}={v * 1000:.1f}ms" for k, v in self._values.items()) + ")"

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)
