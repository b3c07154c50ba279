fn main() {
    psnn_build::bake(&[]);
}
