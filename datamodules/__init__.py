"""Dataset readers (JRDB, KITTI, the generated sample set) and LightningDataModules."""
