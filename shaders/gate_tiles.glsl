// The tiles a gated run recomputes (scale selection by risk). A level's gated run differs from its
// trial run only where an allowance that one of its taps reads changed in between (risk.comp);
// elsewhere the trial's result is the level's. So the trial writes its full result, risk.comp marks
// the 8 x 8 tiles holding a changed allowance, gate_tiles.comp lists every tile that one of those
// reaches with the level's taps (2 steps either way), and the gated run is dispatched indirectly on
// the listed tiles only, four to a 32 x 8 workgroup. On llvmpipe an invocation that returns early
// still costs its group most of a full one (docs/benchmarks.md), so the tiles that need no work must
// not be dispatched at all.
// Tile gating pays only where few tiles are listed: the trial's full result costs 1.4-2x its risk
// entries alone. So the tiles are listed and counted at every level, and the reconstructor turns
// tile gating (FLAG_TILE_GATING) on for a level only where the previous frame listed at most half
// the tiles (lib/src/reconstructor.cpp); without it the trial writes only the risk entries and the
// gated run recomputes every pixel. The output is the same either way.
//
// One storage buffer (binding 32), in 32-bit words:
//   [0, 3)        the gated run's vkCmdDispatchIndirect arguments (x: a workgroup per 4 listed tiles)
//   [3]           how many tiles are listed
//   [4, 4 + T)    per tile (row-major over the tile grid): nonzero where an allowance changed
//   [4 + T, 4 + 2T) the listed tiles, each (tile y << 16) | tile x
//   [4 + 2T, 4 + 2T + 16) per level (the last for the deeper ones too): how many tiles it listed,
//                 which the reconstructor copies out after the levels for the next frame
// with T the tile grid's size. The trial run clears the counts, its level's and its tiles' marks.
#ifndef BNR_GATE_TILES_GLSL
#define BNR_GATE_TILES_GLSL

const int GATE_TILE_SHIFT = 3;    // tiles of 8 x 8 px; must match kGateTile in lib/src/reconstructor.cpp
const int GATE_TILE = 1 << GATE_TILE_SHIFT;
const int GATE_TILES_PER_GROUP = 4;  // 8 x 8 tiles per 32 x 8 workgroup of the gated run
const uint GATE_HEADER = 4u;

layout(set = 0, binding = 32, std430) buffer GateTiles {
    uint gate_tiles[];
};

ivec2 gate_grid() {
    return ivec2((params.width + GATE_TILE - 1) / GATE_TILE, (params.height + GATE_TILE - 1) / GATE_TILE);
}

uint gate_mark_index(ivec2 tile) {
    return GATE_HEADER + uint(tile.y * gate_grid().x + tile.x);
}

uint gate_list_index(uint i) {
    ivec2 g = gate_grid();
    return GATE_HEADER + uint(g.x * g.y) + i;
}

const int GATE_COUNT_LEVELS = 16;  // must match kGateCountLevels in lib/src/reconstructor.cpp

uint gate_level_count_index(int level) {
    ivec2 g = gate_grid();
    return GATE_HEADER + 2u * uint(g.x * g.y) + uint(min(level, GATE_COUNT_LEVELS - 1));
}

#endif
