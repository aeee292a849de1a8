"""Baseline trackers bundled with mot-bench, registered as entry points (``mot-bench list`` shows them).

- ``iou``: :class:`baselines.iou.IOUTracker` (Bochinski et al. 2017), output identical to the reference;
- ``viou``: :class:`baselines.viou.VIOUTracker` (Bochinski et al. 2018), IOU plus visual gap filling;
- ``sort``: :class:`baselines.sort.SORTTracker` (Bewley et al. 2016);
- ``bytetrack``: :class:`baselines.bytetrack.ByteTrackTracker` (Zhang et al. 2022).

Shared pieces: :mod:`baselines.kalman` (the one Kalman filter, with SORT's and ByteTrack's box models),
:mod:`baselines.assignment` (gated Hungarian assignment), :mod:`baselines.common` (input checks, revisions).
Nothing is imported here, so that listing plug-ins does not load OpenCV.
"""
