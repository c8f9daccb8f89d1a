"""The Python module's API: loading, parameters, renders and derivatives,
errors, threads. Scenes come from conftest.py."""
import subprocess
import threading

import numpy as np
import pytest

import penumbra as pn
from conftest import CLI, SHADOW_XML, SILHOUETTE_XML, translate


def test_traverse_round_trip(shadow_scene):
    params = pn.traverse(shadow_scene)
    assert "occ.vertex_positions" in params
    assert params.kind("occ.vertex_positions") == "positions"
    v = params["occ.vertex_positions"]
    assert v.shape == (4, 3) and v.dtype == np.float32
    assert np.allclose(v[:, 2], 1.5)
    params["occ.vertex_positions"] = translate(v, [0.1, 0, 0])
    params.update()
    assert np.allclose(params["occ.vertex_positions"], v + [0.1, 0, 0])
    assert params["plane-bsdf.reflectance.value"].shape == (3,)
    params["plane-bsdf.reflectance.value"] = [0.25, 0.5, 0.75]
    assert np.allclose(params["plane-bsdf.reflectance.value"], [0.25, 0.5, 0.75])


def test_render_follows_parameters(shadow_scene):
    a = pn.render(shadow_scene, spp=8, seed=1)
    assert a.shape == (32, 32, 3) and a.dtype == np.float32
    params = pn.traverse(shadow_scene)
    params["occ.vertex_positions"] = translate(params["occ.vertex_positions"], [0.2, 0, 0])
    # no update(): a render commits pending changes itself
    b = pn.render(shadow_scene, spp=8, seed=1)
    assert np.abs(a - b).sum() > 1.0
    params["occ.vertex_positions"] = translate(params["occ.vertex_positions"], [-0.2, 0, 0])
    params.update()
    c = pn.render(shadow_scene, spp=8, seed=1)
    assert np.abs(a - c).max() < 1e-5


def test_defaults_override(tmp_path):
    far = pn.load_string(SHADOW_XML, ox=9.0)
    assert np.allclose(pn.traverse(far)["occ.vertex_positions"][:, 0].mean(), 9.0)
    path = tmp_path / "s.xml"
    path.write_text(SHADOW_XML)
    s = pn.load_file(path, res=16)
    assert (s.width, s.height) == (16, 16)


def test_deterministic_whatever_the_threads(shadow_scene):
    a = pn.render(shadow_scene, spp=4, seed=7, threads=1)
    b = pn.render(shadow_scene, spp=4, seed=7, threads=2)
    assert np.array_equal(a, b)
    ga = pn.backward(shadow_scene, np.ones_like(a), spp=4, seed=3, threads=1)
    gb = pn.backward(shadow_scene, np.ones_like(a), spp=4, seed=3, threads=2)
    assert all(np.array_equal(ga[k], gb[k]) for k in ga)


@pytest.mark.skipif(not CLI, reason="PN_CLI (the command-line tool) not given")
def test_render_equals_cli(tmp_path, shadow_scene):
    path = tmp_path / "s.xml"
    path.write_text(SHADOW_XML)
    out = tmp_path / "cli.exr"
    subprocess.run([CLI, "render", str(path), "-o", str(out), "--spp", "12", "--seed", "5", "-q"], check=True)
    cli = pn.read_image(out)
    mine = pn.render(shadow_scene, spp=12, seed=5)
    assert np.array_equal(cli, mine)


def test_forward_and_backward_are_adjoint(silhouette_scene):
    s = silhouette_scene
    key = "occ.vertex_positions"
    rng = np.random.default_rng(0)
    tangent = rng.normal(size=(4, 3)).astype(np.float32)
    adjoint = rng.normal(size=(s.height, s.width, 3)).astype(np.float32)
    opts = dict(spp=8, seed=2, sppc=8, sppp=8, sppi=8)
    d = pn.forward(s, key, tangent, **opts)
    g = pn.backward(s, adjoint, keys=[key], **opts)
    lhs = float(np.sum(adjoint.astype(np.float64) * d))
    rhs = float(np.sum(g[key].astype(np.float64) * tangent))
    assert abs(lhs) > 1e-3
    assert abs(lhs - rhs) <= 1e-3 * abs(lhs)


def test_backward_keys_and_shapes(shadow_scene):
    adj = np.ones((32, 32, 3), np.float32)
    g = pn.backward(shadow_scene, adj, spp=2)
    params = pn.traverse(shadow_scene)
    assert set(g) == set(params.keys())
    assert all(g[k].shape == params.shape(k) for k in g)
    g1 = pn.backward(shadow_scene, adj, keys="plane-bsdf.reflectance.value", spp=2)
    assert list(g1) == ["plane-bsdf.reflectance.value"]
    # the plane's albedo brightens every lit pixel
    assert np.all(g1["plane-bsdf.reflectance.value"] > 0)


def test_terms_switch_off(silhouette_scene):
    key = "occ.vertex_positions"
    t = np.tile([1.0, 0.0, 0.0], (4, 1))
    full = pn.forward(silhouette_scene, key, t, spp=4, seed=1)
    off = pn.forward(silhouette_scene, key, t, spp=4, seed=1, sppc=0, sppp=0, sppi=0)
    assert np.abs(full).sum() > 0 and np.all(off == 0)


def test_errors(tmp_path, shadow_scene):
    with pytest.raises(FileNotFoundError):
        pn.load_file(tmp_path / "missing.xml")
    with pytest.raises(pn.SceneError, match=r"<string>:\d+:\d+"):
        pn.load_string("<scene version='3.0.0'><shape type='nonsense'/></scene>")
    with pytest.raises(ValueError):  # SceneError is a ValueError
        pn.load_string("<scene version='3.0.0'><shape")
    params = pn.traverse(shadow_scene)
    with pytest.raises(KeyError, match="occ.vertex_positions"):
        params["occ.nothing"]
    with pytest.raises(ValueError, match="takes 12 values"):
        params["occ.vertex_positions"] = np.zeros((5, 3))
    with pytest.raises(ValueError):
        params["occ.vertex_positions"] = "twelve"
    with pytest.raises(ValueError, match="non-finite"):
        params["occ.vertex_positions"] = np.full((4, 3), np.nan)
    with pytest.raises(ValueError, match="adjoint"):
        pn.backward(shadow_scene, np.ones((3, 3)))
    with pytest.raises(ValueError, match="tangent"):
        pn.forward(shadow_scene, "occ.vertex_positions", np.ones(5))
    with pytest.raises(KeyError):
        pn.forward(shadow_scene, "nope", np.ones(3))
    with pytest.raises(KeyError):
        pn.backward(shadow_scene, np.ones((32, 32, 3)), keys=["nope"])
    with pytest.raises(ValueError):
        pn.render(shadow_scene, spp=-1)
    with pytest.raises(pn.SceneError, match="guiding"):
        pn.set_integrator_options(shadow_scene, guiding="sideways")
    with pytest.raises(pn.SceneError, match="no_such_option"):
        pn.set_integrator_options(shadow_scene, no_such_option=3)
    with pytest.raises(TypeError):
        pn.render("not a scene")
    with pytest.raises(TypeError, match="keywords"):
        pn.render(shadow_scene, 16)
    assert pn.render(shadow_scene, params, spp=1).shape == (32, 32, 3)  # as mi.render(scene, params)
    # after every error the scene still renders
    assert pn.render(shadow_scene, spp=1).shape == (32, 32, 3)


def test_several_sensors():
    body = ("<emitter type='constant'/><shape type='sphere'><bsdf type='diffuse'/></shape>")
    a = ("<sensor type='perspective'><transform name='to_world'><lookat origin='0,0,4' target='0,0,0' up='0,1,0'/>"
         "</transform><film type='hdrfilm'><integer name='width' value='12'/><integer name='height' value='8'/>"
         "</film></sensor>")
    b = ("<sensor type='perspective'><float name='fov' value='50'/><transform name='to_world'>"
         "<lookat origin='3,1,2' target='0,0,0' up='0,1,0'/></transform><film type='hdrfilm'>"
         "<integer name='width' value='10'/><integer name='height' value='6'/></film></sensor>")
    both = pn.load_string("<scene version='3.0.0'>" + a + b + body + "</scene>")
    only_b = pn.load_string("<scene version='3.0.0'>" + b + body + "</scene>")
    assert (both.sensor_count, both.sensor, both.width) == (2, 0, 12)
    # sensor= for one call (as Mitsuba's mi.render(scene, sensor=1)), then back to the scene's
    img = pn.render(both, spp=2, sensor=1)
    assert img.shape == (6, 10, 3)
    assert np.array_equal(img, pn.render(only_b, spp=2))
    assert both.sensor == 0 and pn.render(both, spp=1).shape == (8, 12, 3)
    both.set_sensor(1)
    assert (both.sensor, both.width, both.height) == (1, 10, 6)
    g = pn.backward(both, np.ones((6, 10, 3)), spp=1, sensor=1)
    assert all(np.all(np.isfinite(v)) for v in g.values())
    with pytest.raises(ValueError, match="has 2"):
        both.set_sensor(2)
    with pytest.raises(ValueError):
        pn.render(both, spp=1, sensor=5)


def test_texture_budget(tmp_path):
    # a 512 x 512 texture takes 3 MiB at 12 bytes a texel: refused within 2 MiB, before it is decoded
    pn.write_image(tmp_path / "big.pfm", np.zeros((512, 512, 3), np.float32))
    xml = ("<scene version='3.0.0'><bsdf type='diffuse'>\n<texture type='bitmap' name='reflectance'>"
           "<string name='filename' value='big.pfm'/></texture></bsdf></scene>")
    with pytest.raises(pn.SceneError, match=r"<string>:2:.*big.pfm.*texture budget"):
        pn.load_string(xml, base_dir=tmp_path, texture_budget=2)
    assert pn.load_string(xml, base_dir=tmp_path, texture_budget=4) is not None
    assert pn.load_string(xml, base_dir=tmp_path) is not None
    for bad in (0, -1, 1.5, True, 1 << 25):
        with pytest.raises(ValueError, match="texture_budget"):
            pn.load_string(xml, base_dir=tmp_path, texture_budget=bad)


def test_set_mesh_replaces_topology(shadow_scene):
    params = pn.traverse(shadow_scene)
    v = params["occ.vertex_positions"]
    # the square split into 4 x 4 quads
    n = 5
    xs = np.linspace(v[:, 0].min(), v[:, 0].max(), n)
    ys = np.linspace(v[:, 1].min(), v[:, 1].max(), n)
    grid = np.array([[x, y, 1.5] for y in ys for x in xs], np.float32)
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            faces += [[a, a + 1, a + n + 1], [a, a + n + 1, a + n]]
    before = pn.render(shadow_scene, spp=16, seed=3)
    v_before, f_before = pn.mesh(shadow_scene, "occ")
    assert np.array_equal(v_before, v) and f_before.shape == (2, 3) and f_before.max() == 3
    pn.set_mesh(shadow_scene, "occ", grid, np.array(faces))
    v_after, f_after = pn.mesh(shadow_scene, "occ")
    assert np.array_equal(v_after, grid) and np.array_equal(f_after, faces)
    params = pn.traverse(shadow_scene)
    assert params["occ.vertex_positions"].shape == (25, 3)
    after = pn.render(shadow_scene, spp=16, seed=3)
    # the same square: the same shadow up to the noise of a different triangulation
    assert np.abs(after - before).mean() < 0.05 * before.mean()
    g = pn.backward(shadow_scene, np.ones_like(after), keys=["occ.vertex_positions"], spp=4)
    assert g["occ.vertex_positions"].shape == (25, 3)
    with pytest.raises(ValueError, match="faces index"):
        pn.set_mesh(shadow_scene, "occ", grid, np.array([[0, 1, 99]]))
    with pytest.raises(ValueError, match="no mesh"):
        pn.set_mesh(shadow_scene, "nobody", grid, np.array(faces))


def test_integrator_options(shadow_scene):
    t = np.tile([1.0, 0.0, 0.0], (4, 1))
    a = pn.forward(shadow_scene, "occ.vertex_positions", t, spp=16, seed=1, guiding="none")
    assert pn.stats(shadow_scene)["guiding_seconds"] == 0.0
    b = pn.forward(shadow_scene, "occ.vertex_positions", t, spp=16, seed=1, guiding="grid", guiding_proj=False)
    assert pn.stats(shadow_scene)["guiding_seconds"] > 0.0
    assert not np.array_equal(a, b)
    # the options stay set
    c = pn.forward(shadow_scene, "occ.vertex_positions", t, spp=16, seed=1)
    assert np.array_equal(b, c)


def test_progress_and_cancel(shadow_scene):
    seen = []
    pn.render(shadow_scene, spp=4, progress=lambda phase, f: seen.append((phase, f)))
    assert seen and seen[-1][1] == pytest.approx(1.0)
    with pytest.raises(pn.CancelledError):
        pn.render(shadow_scene, spp=64, progress=lambda phase, f: True)
    assert pn.render(shadow_scene, spp=1).shape == (32, 32, 3)
    # a callback calling into its own scene gets an error, not a deadlock
    errors = []

    def reentrant(phase, f):
        try:
            pn.stats(shadow_scene)
        except pn.Error as e:
            errors.append(str(e))
    pn.render(shadow_scene, spp=4, progress=reentrant)
    assert errors and "progress callback" in errors[0]


def test_renders_release_the_gil():
    big = pn.load_string(SHADOW_XML, threads=1, res=160)
    done = []
    t = threading.Thread(target=lambda: done.append(pn.render(big, spp=64, seed=0)))
    t.start()
    ticks = 0
    while t.is_alive():
        ticks += 1
    t.join()
    assert done and ticks > 1000  # this thread ran while the other rendered


def test_two_scenes_render_concurrently():
    scenes = [pn.load_string(SHADOW_XML, threads=1, res=96) for _ in range(2)]
    events = []
    lock = threading.Lock()

    def run(i):
        def note(phase, f):
            with lock:
                events.append(i)
        pn.render(scenes[i], spp=64, seed=0, progress=note)

    ts = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    first = [events.index(i) for i in range(2)]
    last = [len(events) - 1 - events[::-1].index(i) for i in range(2)]
    # each render reported progress while the other was under way
    assert first[1] < last[0] and first[0] < last[1]
    # and concurrency changed nothing
    assert np.array_equal(pn.render(scenes[0], spp=64, seed=0), pn.render(scenes[1], spp=64, seed=0))


def test_images_round_trip(tmp_path):
    img = np.random.default_rng(1).random((7, 5, 3)).astype(np.float32)
    for ext in ("exr", "npy", "pfm"):
        pn.write_image(tmp_path / ("a." + ext), img)
        assert np.array_equal(pn.read_image(tmp_path / ("a." + ext)), img)
    r = pn.write_derivative_png(tmp_path / "d.png", img - 0.5)
    assert r > 0 and (tmp_path / "d.png").stat().st_size > 0
    with pytest.raises(ValueError):
        pn.write_image(tmp_path / "b.exr", np.zeros((4, 4, 2)))
    with pytest.raises(FileNotFoundError):
        pn.read_image(tmp_path / "none.exr")


class _Interrupted(Exception):
    pass


def test_a_signal_cancels_a_render():
    """Ctrl-C (here SIGINT with a handler that raises) stops a long render
    early: the call raises the handler's exception, the render did not run
    to its end, and the scene renders again afterwards."""
    import signal
    scene = pn.load_string(SHADOW_XML, threads=1, res=128)
    seen = []

    def handler(signum, frame):
        raise _Interrupted()

    old = signal.signal(signal.SIGINT, handler)
    main = threading.main_thread().ident
    timer = threading.Timer(0.3, lambda: signal.pthread_kill(main, signal.SIGINT))
    try:
        timer.start()
        with pytest.raises(_Interrupted):
            pn.render(scene, spp=1 << 14, seed=0, progress=lambda phase, f: seen.append(f))  # minutes
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    assert seen and max(seen) < 0.5
    assert pn.render(scene, spp=1).shape == (128, 128, 3)


def test_mitsuba_compat(tmp_path):
    # an unused property is a SceneWarning naming file:line; strict=True makes it a SceneError
    (tmp_path / "part.xml").write_text('<bsdf type="diffuse" id="grey"/>\n')
    xml = ('<scene version="3.0.0">\n'
           '  <include filename="part.xml"/>\n'
           '  <shape type="sphere"><float name="radius" value="$r"/>\n'
           '    <float name="unused_knob" value="1"/><ref id="grey"/></shape>\n'
           '</scene>\n')
    path = tmp_path / "s.xml"
    path.write_text(xml)
    with pytest.warns(pn.SceneWarning, match=r"s\.xml:4:.*'unused_knob'"):
        s = pn.load_file(path, r=2)  # $r has no <default>: the keyword defines it, as in Mitsuba
    assert pn.traverse(s)["shape_0.radius"][0] == 2.0
    with pytest.raises(pn.SceneError, match=r"s\.xml:4:.*strict"):
        pn.load_file(path, strict=True, r=2)
    with pytest.raises(ValueError, match="'typo'"):
        pn.load_file(path, r=2, typo=1)
