//! Run-time choice of a kernel's build: [`simd_dispatch!`] defines a
//! function that runs the same safe code compiled with AVX-512 BW or AVX2
//! where the running CPU has them (wider vectors), and the portable build
//! (SSE2 on x86-64) everywhere else.

/// Defines `fn NAME(ARGS) -> RET` that evaluates the `avx512` expression
/// (optional) in a build with AVX-512 BW enabled, else the `avx2` one in
/// a build with AVX2, each when the CPU supports it, else `portable`. The
/// expressions call `#[inline(always)]` kernels on the arguments, so that
/// each build gets its own code.
macro_rules! simd_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?;
        avx2: $avx2:expr;
        portable: $portable:expr;
    ) => {
        $(#[$meta])*
        #[allow(unsafe_code)] // reason: calls the AVX2 build of the same safe code after checking the CPU has AVX2
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                /// The same code compiled with AVX2 enabled.
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $avx2
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the running CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $portable
        }
    };
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?;
        avx512: $avx512:expr;
        avx2: $avx2:expr;
        portable: $portable:expr;
    ) => {
        $(#[$meta])*
        #[allow(unsafe_code)] // reason: calls the AVX-512 / AVX2 builds of the same safe code after checking the CPU has them
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                /// The same code compiled with AVX-512 BW enabled.
                #[target_feature(enable = "avx512bw")]
                fn avx512($($arg: $ty),*) $(-> $ret)? {
                    $avx512
                }
                /// The same code compiled with AVX2 enabled.
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $avx2
                }
                if std::arch::is_x86_feature_detected!("avx512bw") {
                    // SAFETY: the running CPU supports AVX-512 BW, checked just above.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the running CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $portable
        }
    };
}
