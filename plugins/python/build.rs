//! With Python: the bridge finds libpython where it was built against (an rpath), and knows its
//! path (to make its symbols global before numpy's extension modules look for them).

fn main() {
    #[cfg(feature = "python")]
    {
        pyo3_build_config::add_libpython_rpath_link_args();
        let config = pyo3_build_config::get();
        if let (Some(dir), Some(name)) = (config.lib_dir(), config.lib_name()) {
            println!(
                "cargo:rustc-env=XFACE_LIBPYTHON={dir}/{}{name}{}",
                std::env::consts::DLL_PREFIX,
                std::env::consts::DLL_SUFFIX
            );
        }
    }
}
