//! Simulated Elmo CiA 402 drives with leg physics (`uwml plant`).
