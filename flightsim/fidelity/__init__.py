"""Motion fidelity: the metrics of a run (:mod:`.metrics`, compiled per configuration in
:mod:`.batch_metrics`), the objective motion cueing test (:mod:`.omct`), the replay's
comparison plots (:mod:`.plots`) and a sweep's report page (:mod:`.report`)."""
