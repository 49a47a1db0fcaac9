"""Model backends of the inference service; each implements a Proposer or Detector protocol."""
