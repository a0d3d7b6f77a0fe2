"""The editor's model without a window: snapping, picking, drags, undo, validation, saving.

Nothing here imports pygame (test_light_imports checks that the model itself does not).
"""

from __future__ import annotations

import pytest

from symnav.app.gui.editor_model import EditorModel, Pick, Tool, load_for_editing, new_track
from symnav.tracks import track_file


def test_model_moves_vertices_and_resizes_obstacles_with_snapping(box_track):
    model = EditorModel(box_track, grid=10.0)
    model.pending = [(20.0, 20.0), (20.0, 80.0)]
    model.finish_wall()
    model.begin_move(model.pick((21.0, 79.0), 3.0), (21.0, 79.0))
    model.move_to((43.0, 92.0))
    assert model.finish()
    assert model.track.walls == (((20.0, 20.0), (40.0, 90.0)),)
    corner = model.pick((170.0, 170.0), 3.0)
    assert corner == Pick("corner", 0, 2)
    model.begin_move(corner, (170.0, 170.0))
    model.move_to((186.0, 204.0))
    model.finish()
    ob = model.track.obstacles[0]
    assert (ob.x, ob.y, ob.width, ob.height) == (130.0, 130.0, 60.0, 70.0)
    assert model.selection == Pick("obstacle", 0)
    model.begin_move(Pick("wall", 0), (30.0, 50.0))
    model.move_to((-500.0, 30.0))  # the whole wall stops at the world's edge
    model.finish()
    assert model.track.walls == (((0.0, 0.0), (20.0, 70.0)),)
    model.snap = False
    model.add_wall_point((5.04, 5.06))
    model.add_wall_point((50.0, 9.0), axis_lock=True)
    model.finish_wall()
    assert model.track.walls[-1] == ((5.0, 5.1), (50.0, 5.1))
    while model.undo():
        pass
    assert model.track == box_track and model.can_redo


def test_model_refuses_to_delete_start_and_collapses_short_walls(corridor):
    model = EditorModel(corridor)
    model.selection = Pick("start")
    assert not model.delete_selected() and "cannot be deleted" in model.status
    model.selection = Pick("vertex", 0, 1)
    assert model.delete_selected()
    assert len(model.track.walls) == 1  # a wall left with one point disappears
    model.tool = Tool.SELECT
    assert model.pick((200.0, 101.0), 2.0) == Pick("wall", 0)


def test_opening_an_unplayable_file_keeps_it_editable(tmp_path, corridor):
    path = tmp_path / "blocked.yaml"
    blocked = track_file.dumps(corridor).replace("position: [40, 60]", "position: [40, 20]")
    path.write_text(blocked, encoding="utf-8")
    track, note = load_for_editing(path)
    assert track.start.position == (40.0, 20.0) and "not playable" in note
    path.write_text("format: 1\nsize: [1, 2, 3]\n", encoding="utf-8")
    with pytest.raises(track_file.TrackFormatError):
        load_for_editing(path)
    track, note = load_for_editing(tmp_path / "fresh.yaml")
    assert track == new_track("fresh") and note.startswith("new track")


def test_saving_validates_first_and_a_blocked_start_is_shown(tmp_path, corridor):
    path = tmp_path / "corridor.yaml"
    model = EditorModel(corridor)
    assert model.start_footprint()[0].shape == (4, 2) and not model.start_footprint()[1]
    assert model.save(path) and model.status == f"saved {path}" and not model.dirty
    assert track_file.load(path) == corridor
    before = path.read_bytes()
    model.set_start((40.0, 20.0))  # the start on the corridor's wall
    assert model.start_footprint()[1]
    assert not model.save(path) and model.status.startswith("not saved:")
    assert "footprint" in model.status and model.dirty and path.read_bytes() == before
    assert model.undo() and not model.dirty and not model.start_footprint()[1]


def test_undo_drops_the_pending_wall_point_by_point(corridor):
    model = EditorModel(corridor)
    assert not model.can_undo and not model.undo() and model.status == "nothing to undo"
    model.set_tool(Tool.WALL)
    for point in [(100.0, 40.0), (100.0, 80.0), (140.0, 80.0)]:
        model.add_wall_point(point)
    assert model.undo() and model.pending == [(100.0, 40.0), (100.0, 80.0)]
    model.set_tool(Tool.SELECT)  # finishes the wall being drawn
    assert model.track.walls[-1] == ((100.0, 40.0), (100.0, 80.0))
    assert model.selection == Pick("wall", 2)
    assert model.undo() and model.track == corridor and model.selection is None
    assert model.redo() and len(model.track.walls) == 3 and not model.redo()
