"""The paper's two benchmark plants: Example 1 (:mod:`.ex1`), Example 2 with baselines and ablations (:mod:`.ex2`)."""
