"""The numba kernels' signatures a run calls (written by ``python -m crossview.cli._warmup
--record``; read by _warmup.py)."""

SIGNATURES = {
    'crossview.model._close_walk:finish_view': [
        "(Array(float64, 2, 'C', False, aligned=True), int64, Array(int64, 2, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), bool, float64, float64, float64, int64)",
    ],
    'crossview.model._close_walk:join_screen': [
        "(Array(float64, 2, 'C', False, aligned=True), float64, Array(bool, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), float64)",
    ],
    'crossview.model._close_walk:overshoot_kernel': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 2, 'C', True, aligned=True), float64, float64, int64, int64, bool)",
    ],
    'crossview.model._kernels:_nearest_segment': [
        "(float64, float64, Array(float64, 2, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), int64, int64, int64, float64, float64)",
    ],
    'crossview.model._kernels:any_far': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), float64, float64, int64)",
    ],
    'crossview.model._kernels:observation_weights': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(int64, 1, 'C', True, aligned=True), Array(bool, 1, 'C', False, aligned=True), float64, float64, float64)",
    ],
    'crossview.model._kernels:polyline_length': [
        "(Array(float64, 2, 'C', True, aligned=True), bool)",
    ],
    'crossview.model._kernels:redundancy_candidates': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True))",
    ],
    'crossview.model._merge_walk:merge_view': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), float64, int64, int64, int64, int64, int64)",
    ],
    'crossview.model._quad_overlap:quad_overlaps': [
        "(Array(float64, 3, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True))",
    ],
    'crossview.model._ray_walls:ray_walls': [
        "(Array(float64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(int64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), bool)",
    ],
    'crossview.model.carving:_bin_nearest': [
        "(Array(float32, 1, 'C', True, aligned=True), Array(int32, 1, 'C', False, aligned=True), int64)",
    ],
    'crossview.model.carving:_seen_through': [
        "(Array(float64, 2, 'C', False, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), float64, float64, Array(uint16, 2, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True))",
    ],
    'crossview.model.pieces:_dp_kept_many': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), int64, float64, bool)",
    ],
    'crossview.planning.occlusion:_blocked': [
        "(Array(float64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(int64, 2, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(uint16, 1, 'C', False, aligned=True), float64)",
    ],
    'crossview.planning.occlusion:_shell_hit': [
        "(float64, float64, float64, float64, Array(float64, 2, 'C', False, aligned=True), Array(int64, 2, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(uint16, 1, 'C', False, aligned=True), float64)",
    ],
    'crossview.rangeimage.readers.ply:_first_items': [
        "(Array(int64, 1, 'C', False, aligned=True), int64)",
    ],
    'crossview.rbuffer._kernels:cull_beams': [
        "(Array(float64, 2, 'C', True, aligned=True), int64, int64, Array(float64, 3, 'C', True, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 3, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), Array(float32, 1, 'C', False, aligned=True), Array(int16, 1, 'C', False, aligned=True), Array(float32, 1, 'C', False, aligned=True))",
    ],
    'crossview.rbuffer._kernels:model_beams': [
        "(Array(float64, 2, 'C', True, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(float32, 2, 'C', False, aligned=True))",
    ],
    'crossview.rbuffer._kernels:record_hits': [
        "(Array(int64, 1, 'C', False, aligned=True), Array(int32, 1, 'C', False, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(int16, 1, 'C', False, aligned=True), float64, Array(float32, 1, 'C', False, aligned=True), Array(int16, 1, 'C', False, aligned=True), Array(float32, 1, 'C', False, aligned=True))",
    ],
    'crossview.sections._pixels:band_field_uniform': [
        "(Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float64, 1, 'C', False, aligned=True), float64, float64, float64, int64, float64, Array(bool, 2, 'C', False, aligned=True), int64, Array(int32, 2, 'C', False, aligned=True))",
    ],
    'crossview.sections._pixels:candidate_indices': [
        "(Array(int32, 2, 'C', False, aligned=True), Array(bool, 2, 'C', False, aligned=True), int64, int64, int64)",
    ],
    'crossview.sections._pixels:find_active_cells': [
        "(Array(int32, 2, 'C', False, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), float64, float64, Array(bool, 2, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True))",
    ],
    'crossview.sections._pixels:median_along': [
        "(Array(float32, 2, 'C', False, aligned=True), int64, int64)",
    ],
    'crossview.sections._pixels:group_spheres': [
        "(Array(float64, 3, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), int64)",
    ],
    'crossview.sections._pixels:tiles_near': [
        "(Array(float64, 3, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), Array(float64, 3, 'C', False, aligned=True), Array(float64, 2, 'C', False, aligned=True), int64, Array(float64, 1, 'C', False, aligned=True), float64, float64, Array(bool, 2, 'C', False, aligned=True))",
    ],
    'crossview.sections._tracing:reverse_curves': [
        "(Array(float64, 2, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True))",
    ],
    'crossview.sections._tracing:to_plane_frames': [
        "(Array(float64, 2, 'C', False, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(float64, 1, 'C', True, aligned=True), Array(float64, 3, 'C', True, aligned=True), Array(float64, 2, 'C', True, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), bool)",
    ],
    'crossview.sections._tracing:trace_curves': [
        "(Array(int32, 2, 'C', False, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), Array(float64, 1, 'C', False, aligned=True), float64, float64, Array(float32, 2, 'C', True, aligned=True), Array(float32, 2, 'C', True, aligned=True), float64, float64, Array(bool, 2, 'C', False, aligned=True), Array(float64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(int64, 1, 'C', False, aligned=True), Array(bool, 1, 'C', False, aligned=True), int64, int64)",
    ],
    'crossview.sensors._cones:unit_directions': [
        "(Array(float64, 3, 'C', False, aligned=True),)",
    ],
    'crossview.sensors._cones:neighbour_chords': [
        "(Array(float64, 3, 'C', True, aligned=True),)",
    ],
    'crossview.sensors._cones:tile_cones': [
        "(Array(float64, 3, 'C', True, aligned=True), int64, int64)",
        "(Array(float64, 3, 'C', False, aligned=True), int64, int64)",
    ],
}
