"""payload_bringup.animation: the GIF drawn with PIL puts each drone where the view
projects it (in its own colour), and the payload at the centre of every frame."""
import numpy as np
from payload_bringup import analyze, animation
from payload_common import params, scene
from PIL import Image
import synthetic_flight


def _nearest(rgb, colours) -> int:
    return int(np.argmin([np.abs(np.asarray(c, dtype=float) - rgb).sum() for c in colours]))


def test_gif_draws_each_drone_where_the_view_projects_it(tmp_path):
    log = synthetic_flight.synthetic_log(300)
    series, info = analyze.log_series(log, params.defaults(), tmp_path / 'bag')
    fs = animation.from_series(series, info)
    path = animation.write_gif(fs, tmp_path / 'f.gif', n_frames=4)
    view = animation.gif_view(fs)
    colours = [animation._shade(c) for c in scene.DRONE_COLOURS]
    with Image.open(path) as im:
        assert im.n_frames == 4 and im.size == animation.GIF_SIZE_PX
        for frame, k in enumerate(animation._frame_steps(fs, 4)):
            im.seek(frame)
            rgb = np.asarray(im.convert('RGB'), dtype=float)
            view.centre = animation._enu(fs.pos[k])
            centre = view.pixels(view.centre)
            np.testing.assert_allclose(centre, view.unit(np.zeros(3)))
            for i in range(4):
                x, y = np.round(view.pixels(animation._enu(fs.drone_pos[k, i]))).astype(int)
                assert _nearest(rgb[y, x], colours) == i, (frame, i)
                assert np.abs(rgb[y, x] - colours[i]).sum() < 60, (frame, i, rgb[y, x])


def test_the_view_is_matplotlibs_up_is_up():
    """Elevation 22 deg, azimuth -60 deg: up is up, east runs to the right, north away."""
    view = animation._View(animation.GIF_SIZE_PX)
    o = view.unit(np.zeros(3))
    east, north, up = (view.unit(np.eye(3)[j]) - o for j in range(3))
    assert up[0] == 0 and up[1] < 0
    assert east[0] > 0 and north[0] > 0 and north[1] < 0 < east[1]
    assert np.dot(view.eye, [0.0, 0.0, 1.0]) > 0    # seen from above
