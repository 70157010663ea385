"""Robot-agnostic human-like motion planner (Eq. 1 of Costa e Silva et al., Pa/Pb NLPs, IPOPT)."""
