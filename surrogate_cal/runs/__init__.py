"""DEM runs: the embedded results store (store) and the resumable parallel sweep into it (sweep): the one door to the lab tests."""
