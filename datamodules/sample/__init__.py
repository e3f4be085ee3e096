"""The generated JRDB-format sample set: people walking in a room, seen by JRDB's stitched
panorama and its two Velodynes, written in JRDB's layout (see ``docs/sample_set.md``)."""

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import SampleSetError, generate_sample_set

__all__ = ["SampleSetConfig", "SampleSetError", "generate_sample_set"]
