"""The certified fit: float64 starts and the extended-precision polish, the Krawczyk certificate, sensitivities and covariance."""
