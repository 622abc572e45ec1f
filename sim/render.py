"""Render a recorded dancebot MuJoCo run to an animated GIF (preview only; checks never run here).

Usage: python render.py MODEL.xml QPOS.json OUT.gif FPS [WIDTH HEIGHT CAMERA]
QPOS.json is a list of qpos rows. Needs mujoco(-core), numpy, PyOpenGL and pillow, which
`dancebot setup mujoco` installs into the project venv. Set MUJOCO_GL=egl on machines
without a display (dancebot does).
"""
import json
import sys

import mujoco
from PIL import Image


def main() -> int:
    model_path, qpos_path, out_path, fps = sys.argv[1:5]
    width = int(sys.argv[5]) if len(sys.argv) > 5 else 480
    height = int(sys.argv[6]) if len(sys.argv) > 6 else 360
    camera = sys.argv[7] if len(sys.argv) > 7 else "track"
    model = mujoco.MjModel.from_xml_path(model_path)
    data = mujoco.MjData(model)
    with open(qpos_path) as f:
        rows = json.load(f)
    renderer = mujoco.Renderer(model, height, width)
    frames = []
    try:
        for row in rows:
            data.qpos[:] = row
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            frames.append(Image.fromarray(renderer.render()))
    finally:
        renderer.close()
    if not frames:
        print("no frames to render", file=sys.stderr)
        return 1
    delay = int(round(1000.0 / float(fps)))
    frames[0].save(out_path, save_all=True, append_images=frames[1:], duration=delay, loop=0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
