"""Which weights of a training run become best.pt and best_paper.pt."""

from __future__ import annotations

import json


class Selection:
    """Which weights become best.pt and best_paper.pt.

    The paper's rule (Sec. IV-B): the training episode with the most steps (ties: more
    explored). The kit's rule: the validation check with the most explored area [m²].
    """

    def __init__(self):
        self.longest = {"steps": -1, "coverage": -1.0, "episode": -1}
        self.most_explored = {"explored_m2": -1.0, "episode": -1}

    def is_longest(self, row: dict) -> bool:
        """Record a training episode; True if it is the longest so far."""
        if (row["steps"], row["coverage"]) <= (self.longest["steps"], self.longest["coverage"]):
            return False
        self.longest = {"steps": row["steps"], "coverage": row["coverage"], "episode": row["episode"]}
        return True

    def explored_most(self, check: dict) -> bool:
        """Record a validation check; True if it explored more than every earlier one."""
        if check["explored_m2_mean"] <= self.most_explored["explored_m2"]:
            return False
        self.most_explored = {"explored_m2": check["explored_m2_mean"], "episode": check["episode"]}
        return True

    def state(self) -> str:
        """Both records as JSON (for a checkpoint)."""
        return json.dumps({"longest": self.longest, "most_explored": self.most_explored})

    def load(self, state: str) -> None:
        """Restore `state()`."""
        saved = json.loads(state)
        self.longest, self.most_explored = saved["longest"], saved["most_explored"]
