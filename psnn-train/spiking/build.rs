fn main() {
    // psnn-core carries no build script (it is the firmware's no_std crate): its sources count here.
    psnn_build::bake(&["../../psnn-core/src", "../../psnn-core/Cargo.toml"]);
}
