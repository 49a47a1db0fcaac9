"""The Unity side of ai2thor's FIFO protocol over the embedded simulator (foresight-thor)."""
