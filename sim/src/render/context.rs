//! The wgpu instance, adapter and device a renderer draws with.
//!
//! Adapter choice follows wgpu's environment variables: `WGPU_BACKEND`
//! (e.g. `vulkan`, `gl`), `WGPU_ADAPTER_NAME` (substring, case-insensitive,
//! e.g. `llvmpipe`), `WGPU_POWER_PREF` (`low`, `high`). Without
//! `WGPU_BACKEND`, Vulkan is opened first and the other backends only when
//! Vulkan has no adapter. Validation errors that wgpu reports outside a
//! call (uncaptured errors) are collected and returned by the next
//! renderer call ([`GpuContext::take_error`]).

use std::sync::{Arc, Mutex};

use super::types::{AdapterSummary, RenderError};

/// An opened adapter and device; cheap to clone, so several renderers (e.g.
/// tests) can share one device.
#[derive(Clone)]
pub struct GpuContext {
    pub(super) adapter: wgpu::Adapter,
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    errors: Arc<Mutex<Vec<String>>>,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.adapter.get_info().name)
            .finish()
    }
}

impl GpuContext {
    /// Opens the adapter chosen by wgpu's environment variables (see the
    /// module doc) and a device on it.
    pub fn new() -> Result<Self, RenderError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, RenderError> {
        let from_env = wgpu::InstanceDescriptor::new_without_display_handle_from_env;
        // Vulkan first: creating the GL backend initialises EGL, which is slow
        // on headless machines. The other backends are tried only when Vulkan
        // offers no adapter, unless WGPU_BACKEND chooses.
        //
        // "error: XDG_RUNTIME_DIR is invalid or not set in the environment."
        // (twice, on stderr, headless Linux) is printed during
        // `request_adapter` / `enumerate_adapters`, not by wgpu or EGL: wgpu
        // enables every WSI instance extension the loader offers, including
        // VK_KHR_wayland_surface; mesa's implicit Vulkan layer
        // VK_LAYER_MESA_device_select (libVkLayer_MESA_device_select.so)
        // then, in each vkEnumeratePhysicalDevices call (ash calls it twice:
        // count, then fill), calls `wl_display_connect(NULL)` to find the
        // compositor's GPU, and libwayland-client logs that line when
        // XDG_RUNTIME_DIR is unset. wgpu 30 offers no option to leave the
        // WSI extensions out, and the remedies inside the process are unsafe
        // (`std::env::set_var` before the loader starts, or
        // `wl_log_set_handler_client`). Setting NODEVICE_SELECT=1 in the
        // environment (the layer's `disable_environment`) or XDG_RUNTIME_DIR
        // stops it.
        let adapter = if wgpu::Backends::from_env().is_some() {
            Self::open_adapter(from_env()).await?
        } else {
            let mut vulkan = from_env();
            vulkan.backends = wgpu::Backends::VULKAN;
            match Self::open_adapter(vulkan).await {
                Ok(a) => a,
                Err(_) => Self::open_adapter(from_env()).await?,
            }
        };
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("tireeye"),
                required_features: wgpu::Features::empty(),
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::Device {
                adapter: info.name.clone(),
                reason: e.to_string(),
            })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&errors);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(Self {
            adapter,
            device,
            queue,
            errors,
        })
    }

    /// The adapter named by `WGPU_ADAPTER_NAME`, or wgpu's choice by
    /// `WGPU_POWER_PREF`, among `desc.backends`.
    async fn open_adapter(desc: wgpu::InstanceDescriptor) -> Result<wgpu::Adapter, RenderError> {
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(wanted) if !wanted.is_empty() => {
                let adapters = instance.enumerate_adapters(backends).await;
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                let wanted_lc = wanted.to_lowercase();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&wanted_lc))
                    .ok_or_else(|| {
                        RenderError::NoAdapter(format!(
                            "no adapter name contains WGPU_ADAPTER_NAME={wanted:?}; available: {names:?}"
                        ))
                    })
            }
            _ => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    ..Default::default()
                })
                .await
                .map_err(|e| RenderError::NoAdapter(e.to_string())),
        }
    }

    /// Name, backend and driver of the adapter.
    pub fn adapter_summary(&self) -> AdapterSummary {
        let info = self.adapter.get_info();
        AdapterSummary {
            name: info.name,
            backend: info.backend.to_string(),
            driver: info.driver,
            driver_info: info.driver_info,
            device_type: format!("{:?}", info.device_type),
        }
    }

    /// The uncaptured errors wgpu reported since the last call, joined, as
    /// one [`RenderError::Gpu`].
    pub(super) fn take_error(&self) -> Result<(), RenderError> {
        let mut v = self
            .errors
            .lock()
            .map_err(|_| RenderError::Gpu("error log poisoned".into()))?;
        if v.is_empty() {
            Ok(())
        } else {
            Err(RenderError::Gpu(v.drain(..).collect::<Vec<_>>().join("; ")))
        }
    }
}
