"""Exporting episodes in other tools' formats (LeRobotDataset v3)."""
