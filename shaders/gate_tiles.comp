#version 450
#extension GL_GOOGLE_include_directive : require
// Scale selection by risk, after risk.comp: lists the tiles the level's gated run must recompute
// (gate_tiles.glsl). One invocation per 8 x 8 tile: a pixel of tile t reads the allowances of its
// taps up to 2 steps away, so t is listed when a tile within ceil(2 step / 8) tiles of it holds an
// allowance that risk.comp changed. Every fourth listed tile adds a workgroup to the gated run's
// indirect dispatch.
#include "bnr_bindings.glsl"
#include "gate_tiles.glsl"

void main() {
    ivec2 grid = gate_grid();
    ivec2 tile = ivec2(gl_GlobalInvocationID.xy);
    if (tile.x >= grid.x || tile.y >= grid.y) return;
    int reach = (2 * params.step_px + GATE_TILE - 1) / GATE_TILE;
    ivec2 lo = max(tile - reach, ivec2(0));
    ivec2 hi = min(tile + reach, grid - 1);
    bool needed = false;
    for (int y = lo.y; y <= hi.y && !needed; ++y)
        for (int x = lo.x; x <= hi.x && !needed; ++x) needed = gate_tiles[gate_mark_index(ivec2(x, y))] != 0u;
    if (!needed) return;
    uint i = atomicAdd(gate_tiles[3], 1u);
    atomicAdd(gate_tiles[gate_level_count_index(params.level)], 1u);
    gate_tiles[gate_list_index(i)] = (uint(tile.y) << 16) | uint(tile.x);
    if (i % uint(GATE_TILES_PER_GROUP) == 0u) atomicAdd(gate_tiles[0], 1u);
}
