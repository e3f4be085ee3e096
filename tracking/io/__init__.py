"""Readers and writers of the dataset files every layer uses (numpy only): KITTI tracking/object
files (``tracking.io.kitti``), the JRDB layout (``tracking.io.jrdb``), image headers, text tables,
and the ``DataFormatError`` that names file, line or frame, and field."""
