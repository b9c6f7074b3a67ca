//! Compiles `proto/tasguard/v1/*.proto` with protox (pure Rust, no system protoc) into the
//! tonic/prost code and a descriptor set for gRPC reflection.
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto");
    let fds = protox::compile(["tasguard/v1/guard.proto"], ["proto"])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out.join("tasguard_descriptor.bin"),
        prost::Message::encode_to_vec(&fds),
    )?;
    // `prost::Name` on every message: the codec counts a request's lists by its schema
    // (src/api/wire.rs) before it decodes.
    let mut config = prost_build::Config::new();
    config.enable_type_names();
    tonic_prost_build::configure()
        .build_server(true)
        .build_client(true)
        // Malformed messages are INVALID_ARGUMENT (src/api/codec.rs), not prost's INTERNAL.
        .codec_path("crate::api::codec::GuardCodec")
        .compile_fds_with_config(fds, config)?;
    Ok(())
}
