"""The browser app of the workcell (`workcell serve`): a viser server that draws the MJCF scene,
runs physics in real time and lets one operator teleoperate and record from a web page.

Modules, one job each: `safety` (bind address, share URL), `geometry` (MJCF geoms to meshes),
`scene` (drawing them and the thread), `stylus` (gizmo poses to Phantom samples, checked),
`physics_loop` (the 1 kHz thread), `recorder` (demonstration files), `seat` (who operates),
`panels` (the GUI), `app` (wiring), `frame` (what one drawn frame carries).
"""
