"""Design tools: identification of the motion base (:mod:`.sysid`), the acceleration-feedback
gain design by root locus (:mod:`.root_locus`), the gain schedule on dynamic pressure
(:mod:`.schedule`) and the automatic tuning of a configuration on a history (:mod:`.tune`)."""
