//! The Vulkan layer on its own (lavapipe, validation on): compute dispatches,
//! uniform and storage bindings, indexed and indirect draws, the depth test,
//! limits as typed errors, and validation messages kept per device.

use cellproj::gpu::{
    shader, Binding, BindingKind, Blend, BufferUsage, ComputeDesc, Cull, Depth, Dispatch, Draw,
    DrawCall, Gpu, Groups, MemoryKind, PipelineDesc, ShaderSource, Stage, TargetDesc, TexelFormat,
};
use cellproj::Error;

fn gpu() -> Gpu {
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    let g = Gpu::new(None).expect("a Vulkan device (lavapipe)");
    assert!(
        g.info.validation,
        "the validation layer must be on in the tests"
    );
    g
}

fn compile(src: &'static str, stage: Stage) -> Vec<u32> {
    let lookup = move |_: &str| Some(src.to_string());
    shader::compile(&ShaderSource { lookup: &lookup }, "test.glsl", stage, &[]).unwrap()
}

fn u32s(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

const FILL: &str = r#"#version 450
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Out { uint v[]; };
layout(std140, binding = 1) uniform U { uvec4 k; };
layout(std430, binding = 2) buffer Args { uint draw[4]; };
layout(push_constant) uniform P { uint add; };
void main() {
    uint i = gl_GlobalInvocationID.x;
    v[i] = i * k.x + add;
    // One invocation writes an indirect draw: 3 vertices, 1 instance.
    if (i == 0u) { draw[0] = 3u; draw[1] = 1u; draw[2] = 0u; draw[3] = 0u; }
}
"#;

const FULLSCREEN_VERT: &str = r#"#version 450
void main() {
    vec2 p = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(p * 2.0 - 1.0, 0.5, 1.0);
}
"#;

const PULL_VERT: &str = r#"#version 450
layout(std430, binding = 0) readonly buffer P { vec4 pos[]; };
void main() { gl_Position = pos[gl_VertexIndex]; }
"#;

const COLOUR_FRAG: &str = r#"#version 450
layout(push_constant) uniform C { vec4 colour; };
layout(location = 0) out vec4 o;
void main() { o = colour; }
"#;

#[test]
fn compute_fills_a_buffer_writes_an_indirect_draw_and_runs_an_indirect_dispatch() {
    let g = gpu();
    let n = 256usize;
    let (out, _) = g
        .upload_buffer(
            &vec![0u8; 4 * n],
            BufferUsage::Storage,
            MemoryKind::Device,
            "out",
        )
        .unwrap();
    let k: [u32; 4] = [3, 0, 0, 0];
    let kb: Vec<u8> = k.iter().flat_map(|x| x.to_le_bytes()).collect();
    let (uni, _) = g
        .upload_buffer(&kb, BufferUsage::Uniform, MemoryKind::Device, "k")
        .unwrap();
    let (args, _) = g
        .upload_buffer(
            &[0u8; 16],
            BufferUsage::Indirect,
            MemoryKind::Device,
            "args",
        )
        .unwrap();
    let cs = compile(FILL, Stage::Compute);
    let p = g
        .create_compute_pipeline(
            &ComputeDesc {
                shader: &cs,
                bindings: &KINDS,
                push_constant_bytes: 4,
            },
            &three(&out, &uni, &args, n),
        )
        .unwrap();
    let ms = g
        .dispatch(&[Dispatch {
            pipeline: &p,
            set: None,
            groups: Groups::Direct([(n / 64) as u32, 1, 1]),
            push: &7u32.to_le_bytes(),
        }])
        .unwrap();
    assert!(ms >= 0.0);
    let v = u32s(&g.read_buffer(&out, 0, 4 * n as u64).unwrap());
    for (i, x) in v.iter().enumerate() {
        assert_eq!(*x, 3 * i as u32 + 7, "element {i}");
    }
    assert_eq!(
        u32s(&g.read_buffer(&args, 0, 16).unwrap()),
        vec![3, 1, 0, 0]
    );
    // An indirect dispatch: the group counts from a buffer (2 × 1 × 1).
    let gargs: Vec<u8> = [2u32, 1, 1, 0]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let (gargs, _) = g
        .upload_buffer(
            &gargs,
            BufferUsage::Indirect,
            MemoryKind::Device,
            "group args",
        )
        .unwrap();
    g.dispatch(&[Dispatch {
        pipeline: &p,
        set: None,
        groups: Groups::Indirect(&gargs, 0),
        push: &100u32.to_le_bytes(),
    }])
    .unwrap();
    let v = u32s(&g.read_buffer(&out, 0, 4 * n as u64).unwrap());
    for (i, x) in v.iter().enumerate() {
        let add = if i < 128 { 100 } else { 7 };
        assert_eq!(
            *x,
            3 * i as u32 + add,
            "element {i} after the indirect dispatch"
        );
    }

    // One pipeline, another binding set: the same shader into a second buffer,
    // the first untouched; a set of another pipeline's layout is refused.
    let (out2, _) = g
        .upload_buffer(
            &vec![0u8; 4 * n],
            BufferUsage::Storage,
            MemoryKind::Device,
            "out2",
        )
        .unwrap();
    /// The fill shader's bindings: its output, the uniform, the draw's arguments.
    const KINDS: [BindingKind; 3] = [
        BindingKind::Storage,
        BindingKind::Uniform,
        BindingKind::Storage,
    ];
    fn three<'a>(
        out: &'a cellproj::gpu::Buffer,
        uni: &'a cellproj::gpu::Buffer,
        args: &'a cellproj::gpu::Buffer,
        n: usize,
    ) -> [Binding<'a>; 3] {
        [
            Binding::Storage {
                buffer: out,
                offset: 0,
                range: 4 * n as u64,
            },
            Binding::Uniform {
                buffer: uni,
                offset: 0,
                range: 16,
            },
            Binding::Storage {
                buffer: args,
                offset: 0,
                range: 16,
            },
        ]
    }
    let bind = |out| three(out, &uni, &args, n);
    let set2 = g.bind_set(&p, &bind(&out2)).unwrap();
    g.dispatch(&[Dispatch {
        pipeline: &p,
        set: Some(&set2),
        groups: Groups::Direct([(n / 64) as u32, 1, 1]),
        push: &5u32.to_le_bytes(),
    }])
    .unwrap();
    let v2 = u32s(&g.read_buffer(&out2, 0, 4 * n as u64).unwrap());
    assert!(
        v2.iter().enumerate().all(|(i, x)| *x == 3 * i as u32 + 5),
        "{v2:?}"
    );
    assert_eq!(u32s(&g.read_buffer(&out, 0, 4 * n as u64).unwrap()), v);
    let other = g
        .create_compute_pipeline(
            &ComputeDesc {
                shader: &cs,
                bindings: &KINDS,
                push_constant_bytes: 4,
            },
            &bind(&out2),
        )
        .unwrap();
    let foreign = g.bind_set(&other, &bind(&out2)).unwrap();
    let e = g
        .dispatch(&[Dispatch {
            pipeline: &p,
            set: Some(&foreign),
            groups: Groups::Direct([1, 1, 1]),
            push: &5u32.to_le_bytes(),
        }])
        .unwrap_err();
    assert!(e.to_string().contains("another pipeline's layout"), "{e}");
    // A set whose resources do not fit the layout is refused when it is made.
    assert!(g.bind_set(&p, &bind(&out2)[..2]).is_err());

    // The draw the compute pass wrote: one full-screen triangle.
    let mut t = g
        .create_target(TargetDesc {
            width: 8,
            height: 6,
            format: TexelFormat::Rgba32f,
            depth: false,
        })
        .unwrap();
    let (vs, fs) = (
        compile(FULLSCREEN_VERT, Stage::Vertex),
        compile(COLOUR_FRAG, Stage::Fragment),
    );
    let pipe = g
        .create_pipeline(
            &PipelineDesc {
                vert: &vs,
                frag: &fs,
                vertex_bindings: &[],
                blend: Blend::Add,
                cull: Cull::None,
                strip: false,
                depth: Depth::Off,
                bindings: &[],
                push_constant_bytes: 16,
            },
            &t,
            &[],
        )
        .unwrap();
    let colour: Vec<u8> = [0.25f32, 0.5, 0.75, 1.0]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    g.draw(
        &t,
        [0.0; 4],
        &[Draw {
            pipeline: &pipe,
            set: None,
            vertex_buffers: &[],
            call: DrawCall::Indirect {
                args: &args,
                offset: 0,
                draws: 1,
            },
            push: &colour,
        }],
    )
    .unwrap();
    let (px, _) = g.readback(&mut t).unwrap();
    assert!(
        px.iter().all(|p| *p == [0.25, 0.5, 0.75, 1.0]),
        "{:?}",
        px[0]
    );
    g.check_validation().unwrap();
}

#[test]
fn indexed_draws_keep_the_nearest_fragment_with_the_depth_test() {
    let g = gpu();
    // Two full-screen triangles: near (z = 0.2) and far (z = 0.8).
    let tri = |z: f32| {
        [
            [-1.0f32, -1.0, z, 1.0],
            [3.0, -1.0, z, 1.0],
            [-1.0, 3.0, z, 1.0],
        ]
    };
    let pos: Vec<u8> = tri(0.2)
        .iter()
        .chain(tri(0.8).iter())
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let (verts, _) = g
        .upload_buffer(&pos, BufferUsage::Storage, MemoryKind::Device, "vertices")
        .unwrap();
    // The near triangle is drawn first, through the indices 0–2; the far one by 3–5.
    let idx: Vec<u8> = [0u32, 1, 2, 3, 4, 5]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let (indices, _) = g
        .upload_buffer(&idx, BufferUsage::Index, MemoryKind::Device, "indices")
        .unwrap();
    let mut t = g
        .create_target(TargetDesc {
            width: 4,
            height: 4,
            format: TexelFormat::Rgba32f,
            depth: true,
        })
        .unwrap();
    let (vs, fs) = (
        compile(PULL_VERT, Stage::Vertex),
        compile(COLOUR_FRAG, Stage::Fragment),
    );
    let res = [Binding::Storage {
        buffer: &verts,
        offset: 0,
        range: pos.len() as u64,
    }];
    let desc = |depth| PipelineDesc {
        vert: &vs,
        frag: &fs,
        vertex_bindings: &[],
        // Max blending: a far fragment that passed would show as red.
        blend: Blend::Max,
        cull: Cull::None,
        strip: false,
        depth,
        bindings: &[BindingKind::Storage],
        push_constant_bytes: 16,
    };
    let colour = |c: [f32; 4]| -> Vec<u8> { c.iter().flat_map(|x| x.to_le_bytes()).collect() };
    let (green, red) = (colour([0.0, 1.0, 0.0, 1.0]), colour([1.0, 0.0, 0.0, 1.0]));
    let frame = |t: &mut cellproj::gpu::Target, depth| {
        let p = g.create_pipeline(&desc(depth), t, &res).unwrap();
        let call = |first| DrawCall::Indexed {
            indices: &indices,
            offset: 0,
            short: false,
            count: 3,
            first,
            vertex_offset: 0,
            instances: 1,
        };
        g.draw(
            t,
            [0.0; 4],
            &[
                Draw {
                    pipeline: &p,
                    set: None,
                    vertex_buffers: &[],
                    call: call(0),
                    push: &green,
                },
                Draw {
                    pipeline: &p,
                    set: None,
                    vertex_buffers: &[],
                    call: call(3),
                    push: &red,
                },
            ],
        )
        .unwrap();
        g.readback(t).unwrap().0
    };
    let nearest = frame(&mut t, Depth::Nearest);
    assert!(
        nearest.iter().all(|p| *p == [0.0, 1.0, 0.0, 1.0]),
        "{:?}",
        nearest[0]
    );
    let both = frame(&mut t, Depth::Off);
    assert!(
        both.iter().all(|p| *p == [1.0, 1.0, 0.0, 1.0]),
        "{:?}",
        both[0]
    );
    g.check_validation().unwrap();
    // A depth-tested pipeline needs a depth attachment.
    let plain = g
        .create_target(TargetDesc {
            width: 4,
            height: 4,
            format: TexelFormat::Rgba32f,
            depth: false,
        })
        .unwrap();
    assert!(matches!(
        g.create_pipeline(&desc(Depth::Nearest), &plain, &res),
        Err(Error::Device(_))
    ));
}

#[test]
fn limits_are_typed_errors_naming_the_vulkan_limit() {
    let g = gpu();
    let limit = |e: Error| match e {
        Error::Limit(l, None) => l,
        other => panic!("expected a limit error without advice, got {other}"),
    };
    let huge = g.caps.max_allocation + 1;
    let l = limit(
        g.create_buffer(
            huge,
            BufferUsage::Storage,
            cellproj::gpu::MemoryLocation::GpuOnly,
            None,
            "huge",
        )
        .err()
        .unwrap(),
    );
    assert_eq!(
        (l.limit, l.asked, l.available),
        ("maxMemoryAllocationSize", huge, g.caps.max_allocation)
    );
    let w = g.caps.limits.max_framebuffer_width + 1;
    let l = limit(
        g.create_target(TargetDesc {
            width: w,
            height: 1,
            format: TexelFormat::Rgba8,
            depth: false,
        })
        .err()
        .unwrap(),
    );
    assert_eq!((l.limit, l.asked), ("maxFramebufferWidth", w as u64));
    let text = Error::Limit(l.clone(), None).advise(|_| Some("use a smaller --size".into()));
    assert!(
        text.to_string().ends_with("; use a smaller --size"),
        "{text}"
    );
    assert!(
        !Error::Limit(l, None).to_string().contains("--"),
        "gpu/ names no flag"
    );
    g.check_validation().unwrap();
}

#[test]
fn validation_messages_stay_with_their_device() {
    let a = gpu();
    let b = gpu();
    // A compute shader reading binding 0 while its layout declares none: the
    // validation layer reports it on `a` only.
    let cs = compile(FILL, Stage::Compute);
    let _ = a.create_compute_pipeline(
        &ComputeDesc {
            shader: &cs,
            bindings: &[],
            push_constant_bytes: 4,
        },
        &[],
    );
    assert!(
        !a.take_validation_messages().is_empty(),
        "the layer saw the bad layout"
    );
    assert!(
        b.take_validation_messages().is_empty(),
        "not blamed on another device"
    );
    b.check_validation().unwrap();
}
