// placeholder: implemented by the core
