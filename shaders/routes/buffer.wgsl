// ---- the buffer route: a texture in, a storage buffer out ----
//
// On a CPU adapter (lavapipe) a textureGather is the cheapest way to fetch a footprint, while
// storage textures go through the image-store path and storage-buffer loads through a loop
// over the lanes; plain storage-buffer stores are cheap. So for 8-bit images the host uses
// this route (an output larger than one binding is made in bands): the source in an r32uint
// (RGBA, and RGB packed into words on upload) or r8uint texture, the output packed as the host
// holds it, BPP bytes a pixel (1 gray, 3 RGB, 4 RGBA; a pipeline constant, so the branches on it
// fold away). 16-bit samples (an r16uint or rgba16uint source) take it too, through
// `remap_buf16`: BPP 2 (a plane) or 8 (RGBA), two samples a word.
// Each invocation makes four neighbouring pixels of a row, which are BPP whole words of the
// output; output rows are padded to whole groups of four. Out-of-range invocations are clamped
// onto the last group instead of returning early, so that no load runs under a partial
// execution mask (which costs on lavapipe); they write the same values again.

override BPP: u32 = 4u;

@group(0) @binding(5) var<storage, read_write> dst_buf: array<u32>;
// The band of output rows this dispatch makes: first row, rows. An output larger than one
// storage-buffer binding is made in bands, each bound to its own range of the buffer.
@group(0) @binding(10) var<uniform> band: vec4<u32>;

// Pixels packed as the host holds them: four RGB pixels in three words, four gray ones in one.
fn rgb_words(v: vec4<u32>) -> vec3<u32> {
    return vec3<u32>((v.x & 0xffffffu) | (v.y << 24u), ((v.y >> 8u) & 0xffffu) | (v.z << 16u), ((v.z >> 16u) & 255u) | (v.w << 8u));
}

fn gray_word(v: vec4<u32>) -> u32 {
    return pack8(v & vec4<u32>(255u));
}

// Writes pixels 4 id.x .. 4 id.x + 3 of row id.y (a row of the plane, in the band): BPP words.
fn store4(id: vec2<u32>, v: vec4<u32>) {
    let w = (id.y - band.x) * ((params.dst.x + 3u) / 4u) * BPP + id.x * BPP;
    if BPP == 1u {
        dst_buf[w] = gray_word(v);
    } else if BPP == 3u {
        let r = rgb_words(v);
        dst_buf[w] = r.x;
        dst_buf[w + 1u] = r.y;
        dst_buf[w + 2u] = r.z;
    } else {
        dst_buf[w] = v.x;
        dst_buf[w + 1u] = v.y;
        dst_buf[w + 2u] = v.z;
        dst_buf[w + 3u] = v.w;
    }
}

// The four pixels of an invocation; those past the row's end repeat its last pixel and land in
// the padding.
fn quad(id: vec2<u32>, k: u32) -> vec2<u32> {
    return vec2<u32>(min(id.x * 4u + k, params.dst.x - 1u), id.y);
}

// The group of four pixels (x from 4 g.x, row band.x + g.y) this invocation makes, clamped to
// the band.
fn clamp_group(g: vec2<u32>) -> vec2<u32> {
    return min(vec2<u32>(g.x, band.x + g.y), vec2<u32>((params.dst.x + 3u) / 4u - 1u, band.x + band.y - 1u));
}

@compute @workgroup_size(8, 8)
fn remap_buf(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = clamp_group(gid.xy);
    store4(id, vec4<u32>(remap8(quad(id, 0u)), remap8(quad(id, 1u)), remap8(quad(id, 2u)), remap8(quad(id, 3u))));
}

// The 16-bit samples of pixels 4 id.x .. 4 id.x + 3 of row id.y: BPP words (2 for a plane, 8
// for RGBA), two samples a word, low half first (the host's little-endian u16).
@compute @workgroup_size(8, 8)
fn remap_buf16(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = clamp_group(gid.xy);
    let a = remap16(quad(id, 0u));
    let b = remap16(quad(id, 1u));
    let c = remap16(quad(id, 2u));
    let d = remap16(quad(id, 3u));
    let w = (id.y - band.x) * ((params.dst.x + 3u) / 4u) * BPP + id.x * BPP;
    if BPP == 2u {
        dst_buf[w] = a.x | (b.x << 16u);
        dst_buf[w + 1u] = c.x | (d.x << 16u);
    } else {
        dst_buf[w] = a.x | (a.y << 16u);
        dst_buf[w + 1u] = a.z | (a.w << 16u);
        dst_buf[w + 2u] = b.x | (b.y << 16u);
        dst_buf[w + 3u] = b.z | (b.w << 16u);
        dst_buf[w + 4u] = c.x | (c.y << 16u);
        dst_buf[w + 5u] = c.z | (c.w << 16u);
        dst_buf[w + 6u] = d.x | (d.y << 16u);
        dst_buf[w + 7u] = d.z | (d.w << 16u);
    }
}
