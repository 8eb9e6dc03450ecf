"""The lab-notebook page of one board (`hilstation report`): figures rendered with pyqtgraph, one HTML file."""
