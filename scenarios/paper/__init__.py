"""The paper's two benchmark plants: Example 1 (:mod:`.ex1`) and Example 2 with the baselines and ablations (:mod:`.ex2`)."""
