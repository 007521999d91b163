"""The Endo AM study on the engine: the monolithic reference (:mod:`.reference`), the
stand-off and orientation metrics (:mod:`.metrics`), the paper's figures (:mod:`.figures`),
the four paper cases (:mod:`.paper_cases`) and the profile of its studies and sweeps
(:mod:`.profile`)."""
