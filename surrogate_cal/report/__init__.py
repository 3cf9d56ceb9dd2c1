"""The HTML reports: shared page parts (html_parts), the calibration report (calibration_report), the comparison (compare_report) and the loop report (loop_report)."""
