"""The ABB YuMi: one model (:mod:`.model`) of its chain, limits, TCP and IK result."""
