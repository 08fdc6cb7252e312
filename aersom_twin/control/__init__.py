"""Controllers, plain numpy (never mujoco): ``flight`` (Eq.FlightControl.*), ``hysteresis``
(Eq.ArmControl.1), ``arm`` (Eq.ArmControl.2-8, Eq.StiffeningLayer.1), ``redundancy`` (Eq.SNP.*).
Each reads ``aersom_twin.interfaces`` snapshots and returns commands, so it runs on the twin,
on replayed data or on hardware alike. Import the subpackages directly."""
