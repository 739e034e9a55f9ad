# lbmlsm::analysis (Appendix B, frequency estimation) and the coupler process.
