"""`faststair plot perception` reconstructs the stairs in front of the robot."""

from faststair.viz.perception import PlotPerceptionArgs


def test_plot_perception(tmp_path, figure):
  out = tmp_path / "perception.png"
  result = PlotPerceptionArgs(out=out, frames=3).run()
  # Four panels (16 x 4.2 in at 100 dpi): the depth image and the two maps fill theirs.
  assert figure(out, size=(1600, 420)).ink() > 0.2
  # Cells next to a riser can read the neighbouring step (the riser's points lie on the edge);
  # the rest are within the sensor's noise.
  assert result["rmse_m"] < 0.05 and result["within_2cm"] > 0.85 and result["coverage"] > 0.3
